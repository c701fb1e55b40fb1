"""Real scenes shipped with lfg: three ETH/UCY pedestrian scenes (see their README)."""

from __future__ import annotations

from pathlib import Path

SCENES = ("seq_eth", "seq_hotel", "zara01")


def scenes_dir() -> Path:
    """The folder of the shipped ETH/UCY scene folders (`lfg/scenes/eth-ucy`)."""
    return Path(__file__).resolve().parents[1] / "scenes" / "eth-ucy"


def scene_dir(name: str) -> Path:
    """One shipped scene folder, e.g. `scene_dir("zara01")`."""
    from lfg.errors import LfgError

    if name not in SCENES:
        raise LfgError("scene", f"unknown scene {name!r}; allowed {list(SCENES)}")
    return scenes_dir() / name
