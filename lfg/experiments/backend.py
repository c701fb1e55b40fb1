"""Where batches of games run: this process, or Ray tasks on a (local or remote) cluster."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from tqdm.auto import tqdm

from lfg.errors import LfgError

BACKENDS = ("local", "ray")


class LocalBackend:
    """Runs each job in this process, in order."""

    name = "local"

    def map(self, fn: Callable[..., Any], jobs: Sequence[tuple], desc: str = "") -> list[Any]:
        return [fn(*job) for job in tqdm(jobs, desc=desc, unit="job", leave=False)]

    def close(self) -> None:
        pass


class RayBackend:
    """Runs each job as a Ray task; `address=None` starts (or joins) a local cluster."""

    name = "ray"

    def __init__(self, address: str | None = None, num_cpus: int | None = None) -> None:
        try:
            import ray
        except ImportError:
            raise LfgError("backend", "the ray backend needs Ray: pip install 'lfg[ray]'") from None
        self._ray = ray
        self._started = not ray.is_initialized()
        if self._started:
            kw: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
            if address:
                kw["address"] = address
            elif num_cpus:
                kw["num_cpus"] = num_cpus
            ray.init(**kw)

    def map(self, fn: Callable[..., Any], jobs: Sequence[tuple], desc: str = "") -> list[Any]:
        ray = self._ray
        remote = ray.remote(fn)
        refs = [remote.remote(*job) for job in jobs]
        index = {r: i for i, r in enumerate(refs)}
        out: list[Any] = [None] * len(refs)
        pending = list(refs)
        with tqdm(total=len(refs), desc=desc, unit="job", leave=False) as bar:
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                for r in done:
                    out[index[r]] = ray.get(r)
                    bar.update(1)
        return out

    def close(self) -> None:
        if self._started:
            self._ray.shutdown()


def make_backend(name: str, address: str | None = None) -> LocalBackend | RayBackend:
    if name == "local":
        return LocalBackend()
    if name == "ray":
        return RayBackend(address)
    raise LfgError("backend", f"unknown backend {name!r}; allowed {list(BACKENDS)}")
