"""`stack train`: CoRE-VLA (or the dense ablation) trained on `stack demos` datasets.

    from stack.train import TrainConfig, load_train_config, prepare, train
    cfg, _ = load_train_config("core_tiny", ["steps=2000"])
    run = prepare(cfg, ["data/fold"], Path("runs/train/core"), resume=False, meta={})
    train(run, Path("runs/train/core"))

See docs/training.md for the recipe, the output folder and the metrics.
"""

from stack.train.config import TrainConfig, load_train_config
from stack.train.trainer import prepare, train

__all__ = ["TrainConfig", "load_train_config", "prepare", "train"]
