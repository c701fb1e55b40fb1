"""Two reproductions side by side: does each table cell's new mean lie in the old 95 %
interval? (`lfg evaluate runs OLD NEW`, docs/reproduction.md.)

A change that is allowed to move the floats (a traced setting, another CPU, a refactor)
must keep the results statistically: every new mean inside the old interval, or a reason.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lfg.errors import LfgError


@dataclass(frozen=True)
class CellChange:
    """One policy in one table cell, in the old run and the new.

    Attributes:
        cell: "kind:n:m" (adversarial: mean game time in steps; cooperative: success rate).
        policy: the row's name.
        old, old_low, old_high: the old mean (or rate) and its 95 % interval.
        new: the new mean (or rate).
    """

    cell: str
    policy: str
    old: float
    old_low: float
    old_high: float
    new: float

    @property
    def inside(self) -> bool:
        """Whether the new mean lies in the old 95 % interval."""
        return self.old_low <= self.new <= self.old_high


def _value(summary: dict[str, Any]) -> float:
    return float(summary["mean"] if "mean" in summary else summary["rate"])


def compare_tables(old: dict[str, Any], new: dict[str, Any]) -> list[CellChange]:
    """Tables II-IV of two `results.json` objects, for the cells and policies both have."""
    cells = []
    for name, res in (("old", old), ("new", new)):
        if "tables" not in res or "cells" not in res["tables"]:
            raise LfgError(name, "has no Tables II-IV results (results.json of `lfg reproduce`)")
        cells.append(res["tables"]["cells"])
    out = []
    for key, c_old in cells[0].items():
        c_new = cells[1].get(key)
        if c_new is None:
            continue
        for policy, s in c_old["summary"].items():
            if policy in c_new["summary"]:
                out.append(
                    CellChange(
                        key,
                        policy,
                        _value(s),
                        float(s["ci95_low"]),
                        float(s["ci95_high"]),
                        _value(c_new["summary"][policy]),
                    )
                )
    return out


def load_results(path: str | Path) -> dict[str, Any]:
    """A reproduction's results.json (or the folder holding it)."""
    p = Path(path)
    if p.is_dir():
        p = p / "results.json"
    if not p.is_file():
        raise LfgError("results", f"no results.json at {path}")
    return json.loads(p.read_text())


def format_changes(changes: list[CellChange]) -> str:
    """A markdown table, one row per cell and policy, with the ones outside marked."""
    lines = [
        "| cell | policy | old mean [95 % interval] | new mean | inside |",
        "|---|---|---|---|---|",
    ]
    for c in changes:
        lines.append(
            f"| {c.cell} | {c.policy} | {c.old:.3f} [{c.old_low:.3f}, {c.old_high:.3f}] "
            f"| {c.new:.3f} | {'yes' if c.inside else '**no**'} |"
        )
    n_in = sum(c.inside for c in changes)
    lines.append("")
    lines.append(f"{n_in} of {len(changes)} new means inside the old 95 % interval.")
    return "\n".join(lines)


__all__ = ["CellChange", "compare_tables", "format_changes", "load_results"]
