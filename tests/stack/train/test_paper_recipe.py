"""The paper-scale training recipes follow the appendix tables."""

from __future__ import annotations

from stack.train.config import load_train_config


def test_paper_train_configs_match_the_appendix():
    for name, steps, floor, base in (("paper_libero", 100_000, 1e-6, 2.5e-5),
                                     ("paper_gr1", 200_000, 5e-7, 4e-5)):
        t, _ = load_train_config(name)
        assert (t.steps, t.batch, t.warmup_steps, t.seed) == (steps, 128, 5000, 42)
        assert (t.lr_action, t.lr_backbone, t.lr_base, t.min_lr) == (1e-4, 1e-5, base, floor)
        assert (t.clip, t.weight_decay, t.schedule) == (1.0, 1e-8, "cosine")
        assert t.policy == name.replace("paper_", "core_")
