"""How a batch is shared among the datasets of a multi-task run (`--data` repeated).

`mix_power` 1 (the default) draws every batch from one permutation of all frames: a
dataset's share of the batches is its share of the frames, as before this existed. Below
1, each dataset gets a fixed number of every batch's slots, in proportion to
frames ** mix_power (0.5: the square root; 0: equal shares), at least one each, filled
from its own stream of seeded permutations. Why: the paper trains on 44 vegetables
demonstrations against 1.3K clothes ones, about 1:50 in frames; by frames alone a batch
of 32 would hold 0.6 vegetables frames on average and about half the batches none,
while equal shares would show each vegetables frame 50 times as often as a clothes
frame. The square root (28 + 4 of 32) keeps the imbalance in spirit and puts vegetables
frames in every batch.

Stateless in the step like `BatchOrder`, so a resumed run sees the same batches, and
the batch is shuffled after it is assembled, so torchrun's per-rank slices mix tasks.
"""

from __future__ import annotations

import numpy as np

from stack.errors import UserError
from stack.train.data import BatchOrder


def mix_slots(frames: list[int], batch: int, power: float) -> list[int]:
    """Each dataset's slots in a batch: proportional to frames ** power (rounded by
    largest remainder, so they sum to `batch`), at least one."""
    if batch < len(frames):
        raise UserError(
            f"batch {batch} cannot give each of {len(frames)} datasets a slot: raise batch "
            "or set mix_power=1 (one permutation over all frames)"
        )
    w = np.asarray(frames, dtype=np.float64) ** power
    want = w / w.sum() * batch
    slots = np.floor(want).astype(int)
    rest = batch - int(slots.sum())
    slots[np.argsort(-(want - slots), kind="stable")[:rest]] += 1
    while (slots == 0).any():  # a tiny dataset still gets one slot, from the largest
        slots[int(np.argmax(slots))] -= 1
        slots[int(np.flatnonzero(slots == 0)[0])] += 1
    return slots.tolist()


class MixedOrder:
    """Which positions of the training ids step s trains on, `slots[d]` from dataset d."""

    def __init__(self, groups: list[np.ndarray], slots: list[int], seed: int) -> None:
        self.groups, self.seed = groups, seed
        # stream d + 1: dataset d's permutations differ from BatchOrder(seed)'s and each other's
        self.orders = [BatchOrder(len(g), k, seed, stream=d + 1)
                       for d, (g, k) in enumerate(zip(groups, slots, strict=True))]

    def at(self, step: int) -> np.ndarray:
        pos = np.concatenate([g[o.at(step)] for g, o in zip(self.groups, self.orders,
                                                              strict=True)])
        return np.random.default_rng([self.seed, step, 9]).permutation(pos)


def batch_order(dataset_of: np.ndarray, batch: int, seed: int,
                power: float) -> tuple[BatchOrder | MixedOrder, dict]:
    """-> (order, what the checkpoint records). `dataset_of[i]`: the dataset of training
    sample i; the order yields positions into that array."""
    n = int(dataset_of.max()) + 1 if len(dataset_of) else 1
    groups = [np.flatnonzero(dataset_of == d) for d in range(n)]
    frames = [len(g) for g in groups]
    if power == 1.0 or n == 1:
        share = [f / max(1, sum(frames)) for f in frames]
        return BatchOrder(len(dataset_of), batch, seed), {
            "mix_power": power, "rule": "one permutation over all frames",
            "frames": frames, "batch_share": [round(s, 4) for s in share]}
    empty = [d for d, f in enumerate(frames) if f == 0]
    if empty:
        raise UserError(
            f"dataset {empty[0] + 1} of --data has no training frame left (val_episodes holds "
            "them all out): lower val_episodes or set mix_power=1"
        )
    slots = mix_slots(frames, batch, power)
    return MixedOrder(groups, slots, seed), {
        "mix_power": power, "rule": "fixed slots per batch, proportional to frames ** mix_power",
        "frames": frames, "slots": slots,
        "batch_share": [round(k / batch, 4) for k in slots]}
