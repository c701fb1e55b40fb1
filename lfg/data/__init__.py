"""Recorded games: the dataset container, the Parquet format, producers."""

from lfg.data.dataset import UNKNOWN_LEADER, Dataset
from lfg.data.parquet import read_dataset, read_datasets, write_dataset

__all__ = ["UNKNOWN_LEADER", "Dataset", "read_dataset", "read_datasets", "write_dataset"]


def __getattr__(name: str):
    # Producers import JAX; load them only when asked for.
    if name == "simulate_dataset":
        from lfg.data.simulate import simulate_dataset

        return simulate_dataset
    if name == "import_eth_ucy":
        from lfg.data.eth_ucy import import_eth_ucy

        return import_eth_ucy
    raise AttributeError(name)
