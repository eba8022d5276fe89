"""Transformer pieces shared by the backbone and the Action DiT (pre-LN, SDPA)."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


def gelu(x: torch.Tensor) -> torch.Tensor:
    # The exact (erf) GELU: this torch's CPU kernel for the tanh approximation is up to
    # 10x slower (10 ms against 1 ms on a training batch of the VL encoder's FFN).
    return F.gelu(x)


def patchify(conv: nn.Conv2d, x: torch.Tensor) -> torch.Tensor:
    """A kernel = stride conv as one matmul over the patches: [N, C, S, S] -> [N, P, d].

    The same numbers as `conv(x).flatten(2).transpose(1, 2)`, at a fraction of the cost
    of mkldnn's convolution on a few small images (the patch projector of the VL encoder
    and the depth encoder).
    """
    N, C, S, _ = x.shape
    p = conv.kernel_size[0]
    n = S // p
    x = x[..., : n * p, : n * p]  # like the conv, drop a remainder that is no full patch
    patches = x.reshape(N, C, n, p, n, p).permute(0, 2, 4, 1, 3, 5).reshape(N, n * n, C * p * p)
    return F.linear(patches, conv.weight.flatten(1), conv.bias)


class SelfAttention(nn.Module):
    def __init__(self, dim: int, heads: int):
        super().__init__()
        self.heads = heads
        self.qkv = nn.Linear(dim, 3 * dim)
        self.out = nn.Linear(dim, dim)

    def forward(self, x: torch.Tensor, mask: torch.Tensor | None = None) -> torch.Tensor:
        B, L, D = x.shape
        q, k, v = self.qkv(x).view(B, L, 3, self.heads, D // self.heads).permute(2, 0, 3, 1, 4)
        y = F.scaled_dot_product_attention(q, k, v, attn_mask=mask)
        return self.out(y.transpose(1, 2).reshape(B, L, D))


class CrossAttention(nn.Module):
    """Queries from action tokens, keys/values from the condition sequence.

    `kv()` projects the condition once per chunk; the K Euler steps reuse it.
    """

    def __init__(self, dim: int, cond_dim: int, heads: int):
        super().__init__()
        self.heads = heads
        self.q = nn.Linear(dim, dim)
        self.kv_proj = nn.Linear(cond_dim, 2 * dim)
        self.out = nn.Linear(dim, dim)

    def kv(self, cond: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        B, L, _ = cond.shape
        D = self.q.out_features
        k, v = self.kv_proj(cond).view(B, L, 2, self.heads, D // self.heads).permute(2, 0, 3, 1, 4)
        return k, v

    def forward(self, x: torch.Tensor, kv: tuple[torch.Tensor, torch.Tensor],
                mask: torch.Tensor | None) -> torch.Tensor:
        B, L, D = x.shape
        q = self.q(x).view(B, L, self.heads, D // self.heads).transpose(1, 2)
        y = F.scaled_dot_product_attention(q, kv[0], kv[1], attn_mask=mask)
        return self.out(y.transpose(1, 2).reshape(B, L, D))


class FeedForward(nn.Module):
    def __init__(self, dim: int, hidden: int, bias: bool = True):
        super().__init__()
        self.fc1 = nn.Linear(dim, hidden, bias=bias)
        self.fc2 = nn.Linear(hidden, dim, bias=bias)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.fc2(gelu(self.fc1(x)))


class EncoderLayer(nn.Module):
    """Self-attention + FFN: the backbone's layer."""

    def __init__(self, dim: int, heads: int, hidden: int):
        super().__init__()
        self.ln1 = nn.LayerNorm(dim)
        self.attn = SelfAttention(dim, heads)
        self.ln2 = nn.LayerNorm(dim)
        self.ffn = FeedForward(dim, hidden)

    def forward(self, x: torch.Tensor, mask: torch.Tensor | None = None) -> torch.Tensor:
        x = x + self.attn(self.ln1(x), mask)
        return x + self.ffn(self.ln2(x))
