"""A small word tokenizer of our own for the embedded backbone.

Instructions are short and domain-specific, so a fixed word list covers them; any other
word gets a stable hashed bucket (crc32, not Python's salted hash) so that unknown words
are still told apart, the same way on every run and machine.
"""

from __future__ import annotations

import re
import zlib

import torch

PAD, BOS, UNK = 0, 1, 2
WORDS = (  # noqa: SIM905 (a word list reads better as text)
    "a an the and then with to of from in on into onto at by up down over under it its "
    "pick place put take move push pull lift drop grasp grab release hold open close "
    "fold unfold flatten half corner edge side left right both arm arms hand gripper "
    "cloth towel shirt napkin fabric cucumber eggplant vegetable vegetables carrot tomato "
    "basket plate bowl cup box table tray drawer top bottom upper lower layer front back "
    "near far center middle red green blue yellow white black small large big cube block "
    "object objects first second next stack insert transfer handover pour wipe"
).split()


class Tokenizer:
    def __init__(self, max_tokens: int, buckets: int):
        self.max_tokens = max_tokens
        self.vocab = {w: i + 3 for i, w in enumerate(WORDS)}
        self.buckets = buckets
        self.size = 3 + len(WORDS) + buckets

    def word_id(self, word: str) -> int:
        if word in self.vocab:
            return self.vocab[word]
        return 3 + len(WORDS) + zlib.crc32(word.encode()) % self.buckets

    def encode(self, text: str) -> list[int]:
        """BOS + word ids, truncated to max_tokens (BOS keeps even an empty prompt non-empty)."""
        words = re.findall(r"[a-z0-9]+", text.lower())
        return [BOS, *(self.word_id(w) for w in words)][: self.max_tokens]

    def batch(self, texts: list[str], length: int | None = None
              ) -> tuple[torch.Tensor, torch.Tensor]:
        """ids [B, T] padded to the longest prompt (or `length`), and a mask of real tokens.

        At batch 1 nothing is padded, so attention needs no mask (the fast path).
        """
        rows = [self.encode(t) for t in texts]
        T = length or max((len(r) for r in rows), default=1)
        ids = torch.full((len(texts), T), PAD, dtype=torch.long)
        for b, row in enumerate(rows):
            ids[b, : len(row)] = torch.tensor(row[:T])
        return ids, ids != PAD
