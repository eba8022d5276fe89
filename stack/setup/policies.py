"""Which policy a run uses: `--policy` resolved to an object with the policy face.

The face (DESIGN.md section 8): `infer(obs, z_mod=1, seed=0, guide=None) -> {"actions":
float32[H+1, 14], ...}` plus `horizon`, `cameras`, `image_size`, `supports_guidance`,
`name`. Accepted specs: `scripted` (the twin's expert), a policy config name (random
init, seeded), a checkpoint path, `zenoh:ENDPOINT` or `openpi:ws://HOST:PORT` (a served
policy); left out, the
task's default (its shipped checkpoint, or the scripted expert until one ships).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from stack.errors import UserError
from stack.paths import REPO_ROOT

SCRIPTED = "scripted"
REMOTE_PREFIX = "zenoh:"
OPENPI_PREFIX = "openpi:"  # a policy served with openpi's protocol
INFERENCE_THREADS = 1  # torch intra-op threads for a local policy (see load)


@dataclass
class PolicyChoice:
    spec: str  # what the user asked for (or the task default)
    kind: str  # scripted | config | checkpoint | remote
    label: str  # what summaries call it
    note: str = ""  # e.g. why the default is the scripted expert


def choose(spec: str | None, task_default: str, task_name: str) -> PolicyChoice:
    if spec is None:
        spec = task_default
        if spec == SCRIPTED:
            return PolicyChoice(
                SCRIPTED,
                "scripted",
                SCRIPTED,
                note=f"default: no trained checkpoint ships for '{task_name}' yet",
            )
        path = (REPO_ROOT / spec).resolve()
        if not path.exists():
            raise UserError(
                f"the default checkpoint for '{task_name}' ({spec}) is missing: "
                f"restore it or pass --policy"
            )
        return PolicyChoice(str(path), "checkpoint", Path(spec).name, note="default checkpoint")
    if not spec.strip():
        raise UserError("--policy is empty: give a checkpoint path, 'scripted', a policy config "
                        "name or zenoh:ENDPOINT (or leave it out for the task's default)")
    if spec == SCRIPTED:
        return PolicyChoice(SCRIPTED, "scripted", SCRIPTED)
    if spec.startswith((REMOTE_PREFIX, OPENPI_PREFIX)):
        return PolicyChoice(spec, "remote", spec)
    if spec.endswith((".yaml", ".yml")):  # a policy config file: an untrained model
        if not Path(spec).is_file():
            raise UserError(f"policy config '{spec}' does not exist: check the path")
        return PolicyChoice(spec, "config", spec)
    if "/" in spec or spec.endswith((".safetensors", ".json")) or Path(spec).exists():
        if not Path(spec).exists():
            raise UserError(f"checkpoint '{spec}' does not exist: check the path")
        return PolicyChoice(spec, "checkpoint", spec)
    return PolicyChoice(spec, "config", spec)


def answers_from_input_alone(choice: PolicyChoice) -> bool:
    """A model on this machine: its chunk depends on the request alone (no twin, clock or
    link), so on simulated time it may compute beside the loop (stack/runtime/channel.py)."""
    return choice.kind in ("checkpoint", "config")


def load(
    choice: PolicyChoice, *, scripted_factory: Any, seed: int = 0, transport: str = "default",
    trace_routing: bool = False,
) -> Any:
    """Build the policy; `scripted_factory()` gives the twin's expert (only the twin has one).
    `trace_routing`: a local CoRE-VLA reports every Euler step's and draw's routing (a
    served one cannot: the transport's reply carries the last step's only)."""
    if choice.kind == "scripted":
        if scripted_factory is None:
            raise UserError("--policy scripted needs the twin: use --robot aloha_twin")
        return scripted_factory()
    if choice.kind == "remote":
        from stack.transport.client import connect_policy
        from stack.transport.session import load_config

        # The deadline is the transport config's request_timeout_s.
        cfg = load_config(transport)
        if choice.spec.startswith(OPENPI_PREFIX):
            from stack.transport.openpi_client import connect_openpi

            return connect_openpi(choice.spec, cfg.request_timeout_s)
        return connect_policy(choice.spec, cfg=cfg)
    import torch

    import policy as policy_pkg

    # A batch-1 chunk is too small to split across cores: a second intra-op thread mostly
    # waits on the first (core_tiny 30 ms with one thread, 130 ms with two while the twin
    # runs beside it), and one thread leaves the other core to physics and rendering. The
    # same count on both sides also keeps served chunks bit-identical to local ones.
    torch.set_num_threads(INFERENCE_THREADS)
    try:
        return (
            policy_pkg.load(choice.spec, seed=seed, trace_routing=trace_routing)
            if choice.kind == "config"
            else policy_pkg.load(choice.spec, trace_routing=trace_routing)
        )
    except UserError:
        raise
    except (policy_pkg.PolicyError, ValueError, KeyError, FileNotFoundError, OSError) as e:
        what = "policy config" if choice.kind == "config" else "checkpoint"
        raise UserError(f"cannot load {what} '{choice.spec}': {e}") from None
