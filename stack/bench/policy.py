"""`stack bench policy`: CoRE-VLA's cost, measured side by side with the dense ablation.

All figures come from one run, with core and dense calls interleaved so that the
machine's other load hits both alike. Batch-1 figures run with the stack's inference
thread count (`stack.setup.policies.INFERENCE_THREADS`, one: at this size a second intra-op
thread only waits); the large figures use both cores.

- chunk_ms_p50/p99: one `core_tiny` chunk (encode once + K Euler steps, batch 1);
  rtc_chunk_ms_p50: the same with real-time-chunking guidance; dense_chunk_ms_p50:
  `dense_tiny` (the RGB-only dense baseline); shipped_rtc_chunk_ms_p50: the chunk
  `stack run` computes with the shipped fold checkpoint (its horizon and its
  `shipped_draws` flow samples, guided).
- core_over_dense_flops: Action-DiT FLOPs of one velocity evaluation, counted with
  torch's FlopCounterMode, of `core_tiny` against its dense twin (the same config with
  `dense: true`, fed the same condition sequence); paper_bound = 1 - (1 - rho) eta, with
  eta the share of the dense twin's counted FLOPs in the blocks CoRE replaces.
- core_over_dense_time: the same two Action DiTs' wall time, batch 1.
  core_over_dense_time_shipped: the same for the shipped fold checkpoint's config
  against its dense twin, at its draws per chunk (one encoded observation, as the
  runtime samples them).
- core_over_dense_time_large / paper_bound_large: the LIBERO-scale Action DiT (16 layers,
  hidden 1024, cross-attention dim 2560) at batch 8 against its dense twin, on a random
  condition sequence of Qwen3-VL width (no VLM weights are needed for the DiT's cost).
  expert_read_ms_large: one pass over every expert weight of that DiT (a sum): the least
  time a batch that reaches all experts must spend streaming them from memory.
  memory_floor_large: the time ratio that streaming alone allows, if the dense blocks
  keep their time, the replaced share eta of the dense time shrinks to rho, and reading
  the experts overlaps perfectly with that compute:
  1 - eta + max(rho eta, expert_read_ms / dense_ms). Above paper_bound_large, the
  machine's memory bandwidth, not the routing, sets how close CoRE can get.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import torch

import policy
from policy.dit import ActionDiT, repeat_prep
from policy.flops import count_flops
from policy.params import cross_dim
from stack.runtime.progress import bar
from stack.setup import policies
from stack.setup.policies import INFERENCE_THREADS
from stack.setup.run_config import load_run_config

LARGE_THREADS = 2  # the large DiT's GEMMs and its weight streaming both use every core
# LIBERO scale: 2 cameras x 7 x 7 merged Qwen3-VL patches, ~30 text tokens, and
# 2 x 8 x 8 depth tokens from the 28-px conv projector: L_c = 256
LARGE_COND = 256


def large_config() -> policy.PolicyConfig:
    """The LIBERO Action DiT's first 8 layers (hidden 1024, cross-attention 2560), which
    hold all four of its CoRE layers (2, 4, 6, 8); its other 8 layers are dense in both
    models and would only add the same time to each, at twice the bench's run time."""
    return policy.load_config("core_libero", {"dit_layers": 8})


def _obs(p: policy.Policy, seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    S = p.image_size
    return {"images": {c: rng.integers(0, 256, (S, S, 3), dtype=np.uint8) for c in p.cameras},
            "depth": {c: rng.uniform(0.3, 1.5, (S, S)).astype(np.float32) for c in p.cameras},
            "state": p.model.action_mean.numpy().copy(), "prompt": "fold the cloth in half"}


def _median(xs: list[float]) -> float:
    return float(np.median(xs))


def _timed(fn) -> float:
    t = time.perf_counter()
    fn()
    return (time.perf_counter() - t) * 1e3


def _guide(p: policy.Policy, obs: dict) -> dict:
    """An RTC guide toward the policy's previous chunk, as the executor sends it."""
    w = np.zeros(p.horizon, np.float32)
    w[:4] = 1.0  # frozen: the steps that run while inferring (4 x 20 ms)
    w[4:10] = np.linspace(1.0, 0.0, 8)[1:-1]  # soft decay, then free
    return {"actions": p.infer(obs, seed=0)["actions"], "weights": w, "max_weight": 5.0}


def chunk_latency(shipped: policy.Policy, rounds: int = 30) -> dict:
    core, dense = policy.load("core_tiny", seed=0), policy.load("dense_tiny", seed=0)
    obs = _obs(core)
    guide, shipped_guide = _guide(core, obs), _guide(shipped, obs)
    runs = {"core": lambda i: core.infer(obs, seed=i),
            "rtc": lambda i: core.infer(obs, seed=i, guide=guide),
            "dense": lambda i: dense.infer(obs, seed=i),
            "shipped": lambda i: shipped.infer(obs, seed=i, guide=shipped_guide)}
    for i in range(3):  # warm-up (allocator, first-call costs)
        for f in runs.values():
            f(i)
    t: dict[str, list[float]] = {k: [] for k in runs}
    for i in range(rounds):
        for k, f in runs.items():
            t[k].append(_timed(lambda f=f, i=i: f(i)))
    return {"chunk_ms_p50": _median(t["core"]), "chunk_ms_p99": float(np.percentile(t["core"], 99)),
            "rtc_chunk_ms_p50": _median(t["rtc"]), "dense_chunk_ms_p50": _median(t["dense"]),
            "shipped_rtc_chunk_ms_p50": _median(t["shipped"])}


def _dit_pair(core_cfg: policy.PolicyConfig, batch: int, cond_len: int | None, seed: int = 0):
    """The CoRE DiT and its dense twin, with prepared inputs for one velocity evaluation."""
    dense_cfg = dataclasses.replace(core_cfg, dense=True, n_general=1, n_modality=0)
    g = torch.Generator().manual_seed(seed)
    out = []
    for cfg in (core_cfg, dense_cfg):
        with torch.random.fork_rng():
            torch.manual_seed(seed)
            dit = ActionDiT(cfg, cross_dim(cfg)).eval().requires_grad_(False)
        out.append(dit)
    dc = cross_dim(core_cfg)
    if cond_len is None:  # the real condition of an embedded policy: encode one observation
        p = policy.Policy(policy.build(core_cfg, seed=seed))
        obs = _obs(p)
        m = p.model
        images = torch.from_numpy(np.stack([obs["images"][c] for c in p.cameras]))[None]
        depth = torch.from_numpy(np.stack([obs["depth"][c] for c in p.cameras]))[None]
        with torch.no_grad():
            cond, valid, g_vec, _ = m.condition(images, torch.ones(1, dtype=torch.long), depth,
                                                [obs["prompt"]])
        state = m.norm_state(torch.from_numpy(obs["state"])[None])
    else:
        cond = torch.randn(batch, cond_len, dc, generator=g)
        valid = torch.ones(batch, cond_len, dtype=torch.bool)
        g_vec = torch.randn(batch, dc, generator=g)
        state = torch.randn(batch, core_cfg.state_dim, generator=g)
    z = torch.ones(batch, dtype=torch.long)
    x = torch.randn(batch, core_cfg.horizon, core_cfg.action_dim, generator=g)
    tau = torch.full((batch,), 0.5)
    with torch.no_grad():
        preps = [dit.prepare(cond, valid, g_vec, z[: cond.shape[0]], state) for dit in out]
    if cond.shape[0] < batch:  # draws for one observation, as the runtime samples them
        preps = [repeat_prep(prep, batch) for prep in preps]
    return [(dit, (x, tau, prep)) for dit, prep in zip(out, preps, strict=True)]


def dit_ratios(core_cfg: policy.PolicyConfig, batch: int, cond_len: int | None,
               rounds: int) -> dict:
    (core, c_args), (dense, d_args) = _dit_pair(core_cfg, batch, cond_len)
    with torch.no_grad():
        f_core, _ = count_flops(core, *c_args)
        f_dense, per = count_flops(dense, *d_args)
        replaced = sum(per.get(f"ActionDiT.layers.{i}.conditional", 0)
                       for i in core_cfg.core_layers)
        eta = replaced / f_dense
        rho = core_cfg.k_selected / core_cfg.num_action_tokens  # floor(rho L_a) / L_a
        experts = [layer.conditional.experts for layer in core.layers
                   if hasattr(layer.conditional, "experts")]
    with torch.inference_mode():  # as `Policy.infer` samples without guidance
        read = [_timed(lambda: [e.w1.sum() + e.w2.sum() for e in experts]) for _ in range(3)]
        core(*c_args), dense(*d_args)  # warm-up
        tc, td = [], []
        for _ in range(rounds):
            tc.append(_timed(lambda: core(*c_args)))
            td.append(_timed(lambda: dense(*d_args)))
    dense_ms, read_ms = _median(td), min(read)
    return {"flops": f_core / f_dense, "bound": 1.0 - (1.0 - rho) * eta,
            "time": _median(tc) / dense_ms, "eta": eta, "core_ms": _median(tc),
            "dense_ms": dense_ms, "expert_read_ms": read_ms,
            "memory_floor": 1.0 - eta + max(rho * eta, read_ms / dense_ms)}


def shipped_policy(task: str = "fold") -> policy.Policy:
    """The task's default policy as `stack run` picks it, when it is a checkpoint
    (`core_tiny` at a random init while the scripted expert is the default)."""
    choice = policies.choose(None, load_run_config("aloha_twin", task).task.default_policy, task)
    return policy.load(choice.spec) if choice.kind == "checkpoint" else policy.load("core_tiny")


def run() -> dict:
    torch.set_num_threads(INFERENCE_THREADS)
    shipped = shipped_policy()
    draws = shipped.config.samples
    with bar(4, "bench policy", "part") as progress:
        progress.set_postfix_str("chunk latency")
        figures = chunk_latency(shipped)
        progress.update(1)
        progress.set_postfix_str("DiT time, batch 1")
        tiny = policy.load_config("core_tiny")
        small = dit_ratios(tiny, batch=1, cond_len=None, rounds=100)
        progress.update(1)
        progress.set_postfix_str("DiT time, shipped checkpoint")
        at_shipped = dit_ratios(shipped.config, batch=draws, cond_len=None, rounds=100)
        progress.update(1)
        progress.set_postfix_str("hidden-1024 DiT, batch 8")
        torch.set_num_threads(LARGE_THREADS)
        large = dit_ratios(large_config(), batch=8, cond_len=LARGE_COND, rounds=5)
        progress.update(1)
    figures.update({"core_over_dense_flops": small["flops"], "paper_bound": small["bound"],
                    "core_over_dense_time": small["time"],
                    "core_over_dense_time_shipped": at_shipped["time"],
                    "shipped_draws": draws, "shipped_horizon": shipped.horizon,
                    "core_over_dense_time_large": large["time"],
                    "paper_bound_large": large["bound"],
                    "expert_read_ms_large": large["expert_read_ms"],
                    "memory_floor_large": large["memory_floor"],
                    "threads": INFERENCE_THREADS, "threads_large": LARGE_THREADS})
    return figures


if __name__ == "__main__":  # details beyond the contract's keys, for development
    torch.set_num_threads(INFERENCE_THREADS)
    print(dit_ratios(policy.load_config("core_tiny"), 1, None, 200))
    torch.set_num_threads(LARGE_THREADS)
    print(dit_ratios(large_config(), 8, LARGE_COND, 3))
