"""One-file checkpoints: weights, config, preprocessing statistics, metrics, version.

Layout (little-endian):
    b"LFGMODEL" | u32 format | u64 header length | header JSON (UTF-8)
    | u64 payload length | payload | sha256 of everything before it (32 bytes)
The payload is the Equinox serialisation of the network weights, followed (in training
checkpoints) by that of the optimiser state; the header records their byte sizes.
Files are written to a temporary file in the same folder and moved into place with
`os.replace`, so a reader never sees a half-written checkpoint. Every way a file can be
wrong (missing, truncated, corrupted, other format or package version, config that does
not match the weights) becomes an `LfgError` naming the file.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import struct
from pathlib import Path
from typing import Any

import equinox as eqx
import jax
import numpy as np

import lfg
from lfg.errors import LfgError
from lfg.fileio import atomic_output
from lfg.model.bundle import LeadershipModel
from lfg.model.network import ModelConfig, ModelParams, PairwiseNet
from lfg.model.preprocess import Normaliser

MAGIC = b"LFGMODEL"
FORMAT = 1
_PRE = struct.Struct("<8sIQ")
_LEN = struct.Struct("<Q")
_DIGEST = 32


def _compatible_version(saved: str) -> bool:
    """Same major version, and same minor while the package is 0.x (semver)."""
    try:
        a = [int(x) for x in str(saved).split(".")[:2]]
        b = [int(x) for x in lfg.__version__.split(".")[:2]]
    except ValueError:
        return False
    return a[0] == b[0] and (a[0] > 0 or a[1] == b[1])


def _leaves_bytes(tree: Any) -> bytes:
    buf = io.BytesIO()
    eqx.tree_serialise_leaves(buf, tree)
    return buf.getvalue()


def write_checkpoint(
    path: str | os.PathLike,
    params: ModelParams,
    info: dict[str, Any] | None = None,
    opt_state: Any = None,
) -> Path:
    """Write a checkpoint atomically. `info` must be JSON-serialisable."""
    path = Path(path)
    net_b = _leaves_bytes(params.net)
    opt_b = b"" if opt_state is None else _leaves_bytes(opt_state)
    header = {
        "format": FORMAT,
        "lfg_version": lfg.__version__,
        "model_config": params.config.to_dict(),
        "normaliser": params.norm.to_dict(),
        "net_nbytes": len(net_b),
        "opt_nbytes": len(opt_b),
        "info": info or {},
    }
    hb = json.dumps(header, allow_nan=False).encode()
    payload = net_b + opt_b
    body = _PRE.pack(MAGIC, FORMAT, len(hb)) + hb + _LEN.pack(len(payload)) + payload
    blob = body + hashlib.sha256(body).digest()
    with atomic_output(path) as tmp, tmp.open("wb") as f:
        f.write(blob)
        f.flush()
        os.fsync(f.fileno())
    return path


def read_checkpoint(path: str | os.PathLike) -> tuple[dict[str, Any], bytes, bytes]:
    """Check a checkpoint file and return (header, weight bytes, optimiser bytes)."""
    path = Path(path)
    field = f"model file {path}"
    if not path.is_file():
        raise LfgError(field, "does not exist (or is not a file)")
    blob = path.read_bytes()
    if len(blob) < _PRE.size + _LEN.size + _DIGEST:
        raise LfgError(field, f"is truncated or not an lfg model ({len(blob)} bytes)")
    magic, fmt, hlen = _PRE.unpack_from(blob, 0)
    if magic != MAGIC:
        raise LfgError(field, "is not an lfg model file (bad magic bytes)")
    if fmt != FORMAT:
        raise LfgError(field, f"has checkpoint format {fmt}; this lfg reads format {FORMAT}")
    off = _PRE.size + hlen
    if off + _LEN.size + _DIGEST > len(blob):
        raise LfgError(field, "is truncated (header cut short)")
    (plen,) = _LEN.unpack_from(blob, off)
    end = off + _LEN.size + plen
    if end + _DIGEST != len(blob):
        raise LfgError(
            field,
            f"is truncated or has trailing bytes ({len(blob)} bytes, expected {end + _DIGEST})",
        )
    if hashlib.sha256(blob[:end]).digest() != blob[end:]:
        raise LfgError(field, "is corrupted (checksum mismatch)")
    try:
        header = json.loads(blob[_PRE.size : off].decode())
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise LfgError(field, f"has an unreadable header ({e})") from None
    need = (
        "format",
        "lfg_version",
        "model_config",
        "normaliser",
        "net_nbytes",
        "opt_nbytes",
        "info",
    )
    if not isinstance(header, dict) or any(k not in header for k in need):
        raise LfgError(field, f"header lacks required keys {need}")
    if not _compatible_version(header["lfg_version"]):
        raise LfgError(
            field,
            f"was written by lfg {header['lfg_version']}, incompatible with lfg {lfg.__version__}",
        )
    payload = blob[off + _LEN.size : end]
    nb, ob = header["net_nbytes"], header["opt_nbytes"]
    if not (isinstance(nb, int) and isinstance(ob, int) and nb + ob == len(payload)):
        raise LfgError(field, "payload sizes do not match the header")
    return header, payload[:nb], payload[nb:]


def _deserialise(data: bytes, like: Any, field: str, what: str) -> Any:
    try:
        out = eqx.tree_deserialise_leaves(io.BytesIO(data), like)
    except Exception as e:  # eqx/numpy raise many types for a mismatched tree
        raise LfgError(
            field, f"{what} do not match the model config ({type(e).__name__}: {e})"
        ) from None
    leaves = jax.tree.leaves(eqx.filter(out, eqx.is_array))
    if not all(
        np.isfinite(np.asarray(x)).all() for x in leaves if np.issubdtype(x.dtype, np.floating)
    ):
        raise LfgError(field, f"{what} contain NaN or infinite values")
    return out


def params_from_header(path: str | os.PathLike, header: dict, net_b: bytes) -> ModelParams:
    """Rebuild `ModelParams` from a checked header and weight bytes."""
    field = f"model file {path}"
    try:
        cfg = ModelConfig.from_dict(header["model_config"])
    except (LfgError, TypeError) as e:
        raise LfgError(field, f"has an invalid model config: {e}") from None
    try:
        norm = Normaliser.from_dict(header["normaliser"], cfg.n_features)
    except (KeyError, TypeError, ValueError) as e:
        raise LfgError(field, f"has invalid preprocessing statistics: {e}") from None
    skeleton = PairwiseNet(cfg, key=jax.random.PRNGKey(0))
    net = _deserialise(net_b, skeleton, field, "weights")
    return ModelParams(net, norm, cfg)


def save_model(
    path: str | os.PathLike,
    model: LeadershipModel | ModelParams,
    info: dict[str, Any] | None = None,
) -> Path:
    """Save a model (weights, config, statistics, `info` metadata) as one file."""
    if isinstance(model, LeadershipModel):
        params, meta = model.params, dict(model.info)
    else:
        params, meta = model, {}
    meta.update(info or {})
    return write_checkpoint(path, params, meta)


def load_model(path: str | os.PathLike) -> LeadershipModel:
    """Load and check a model file (a training checkpoint loads too)."""
    header, net_b, _ = read_checkpoint(path)
    params = params_from_header(path, header, net_b)
    info = dict(header["info"])
    info["lfg_version"] = header["lfg_version"]
    return LeadershipModel(params, info)


def load_opt_state(path: str | os.PathLike, opt_b: bytes, like: Any) -> Any:
    """Optimiser state of a training checkpoint, shaped like `like`."""
    if not opt_b:
        raise LfgError(f"model file {path}", "holds no optimiser state (not a training checkpoint)")
    return _deserialise(opt_b, like, f"model file {path}", "optimiser state")
