"""Pairwise leadership scores (paper Sec. III-A): P-P and P-E layer-norm LSTMs.

Public API (see docs/model.md):
    train(datasets, config, out_path, init_from=None, progress=True, resume=True)
    TrainConfig, TrainResult, recipe(name, **overrides)
    load_model(path) -> LeadershipModel; save_model(path, model, info=None)
    LeadershipModel.scores(...), .init_stream(...), .step_stream(...)
    ModelConfig, FEATURES, DEFAULT_FEATURES
    bench_train(...), bench_infer(...)
"""

from lfg.model.bench import bench_infer, bench_train
from lfg.model.bundle import LeadershipModel
from lfg.model.checkpoint import load_model, save_model
from lfg.model.features import DEFAULT_FEATURES, FEATURES
from lfg.model.network import ModelConfig
from lfg.model.recipes import RECIPES, recipe
from lfg.model.streaming import StreamState
from lfg.model.train import TrainConfig, TrainResult, train

__all__ = [
    "DEFAULT_FEATURES",
    "FEATURES",
    "RECIPES",
    "LeadershipModel",
    "ModelConfig",
    "StreamState",
    "TrainConfig",
    "TrainResult",
    "bench_infer",
    "bench_train",
    "load_model",
    "recipe",
    "save_model",
    "train",
]
