"""Training samples from `stack demos` datasets (stack/data/dataset.py), memory-mapped.

A sample is one stored frame at control step k and the chunk `action[k : k + H + 1]`
that followed it, padded at the episode's end by repeating the last action (the robot
holds still; zeros would decode to a jump toward the dataset mean). With `creep_speed`
the steps where the expert's command creeps are cut from the action timeline first
(`kept_steps`), so a frame's chunk is the next H + 1 commands that stand or move.
Images stay uint8 (the policy normalizes them); depth goes from millimetres to metres,
0 = no reading.
Every episode is checked when opened, so a broken dataset fails before training
starts, with one line naming the episode and the fix.
"""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from stack.data.dataset import DatasetInfo, complete_episodes, load_episode
from stack.data.lerobot.reader import read_lerobot
from stack.errors import UserError

# A joint the demonstrations barely move must not amplify sensor noise into huge
# normalized inputs: standard deviations are floored (rad, or gripper units).
STD_FLOOR = 0.01
LEROBOT = "lerobot:"  # --data lerobot:PATH: a LeRobot v3 dataset
STILL = 1e-6  # rad/s: a command moving slower than this stands still (the expert waits)


@dataclass
class Episode:
    path: Path
    seed: int
    prompt: str
    frame_step: np.ndarray  # int32 [F]
    rgb: np.ndarray  # uint8 [F, n_cams, S, S, 3] (memory-mapped)
    depth: np.ndarray  # uint16 [F, n_cams, S, S] millimetres (memory-mapped)
    state: np.ndarray  # float32 [F, state_dim]
    actions: np.ndarray  # float32 [T, action_dim]: the chosen action stream
    kept: np.ndarray  # int [M]: the steps the chunks keep (all of them without cuts)
    code_revision: str = "unrecorded"  # the commit that made it (older datasets: none)


def kept_steps(actions: np.ndarray, speed: float, fps: float) -> np.ndarray:
    """The steps the chunks keep: all but those where the command creeps, moving but slower
    than `speed` in every joint (rad/s, gripper units/s); `speed` 0 keeps every step.

    Why: a min-jerk segment spends its last tenth of the time on a thousandth of the path,
    so the frames of its end look like the arrival while their chunks say "act in 0.1 s"
    through "act in 0.5 s". Deployed, a policy eases into the pose and keeps predicting
    the next act (the fold's release) for the far end of its chunk, which a receding
    horizon never executes. Cut the creep and those frames say what the arrival says.
    An exact stop is the expert's deliberate wait (for the gripper to close, the cloth to
    settle) and stays: cut, the policy lifted before its grip held and let go before the
    cloth lay (docs/training.md).
    """
    if speed <= 0.0:
        return np.arange(len(actions))
    per_s = np.abs(np.diff(actions, axis=0)).max(axis=1) * fps
    creeping = (per_s > STILL) & (per_s < speed)
    return np.flatnonzero(np.concatenate([[True], ~creeping]))


def _fix(path: Path) -> str:
    return f"delete {path} and re-run `stack demos` with the same --out (it resumes)"


def _read_episode(path: Path) -> dict:
    try:
        return load_episode(path, mmap=True)
    except (OSError, ValueError, json.JSONDecodeError, UnicodeDecodeError) as e:
        raise UserError(
            f"episode {path} is unreadable ({type(e).__name__}): {_fix(path)}"
        ) from None


def _open_episode(
    path: Path, raw: dict, info: DatasetInfo, stream: str, creep_speed: float
) -> Episode:
    F, n, S = len(raw["frame_step"]), len(info.cameras), info.image_size
    want = {
        "rgb": ((F, n, S, S, 3), np.uint8),
        "depth": ((F, n, S, S), np.uint16),
        "frame_step": ((F,), np.int32),
    }
    for key, (shape, dtype) in want.items():
        a = raw[key]
        if a.shape != shape or a.dtype != dtype:
            raise UserError(
                f"episode {path}: {key} is {a.dtype}{list(a.shape)}, expected "
                f"{np.dtype(dtype)}{list(shape)}: {_fix(path)}"
            )
    state, actions = np.asarray(raw["state"]), np.asarray(raw[stream])
    if F == 0 or state.ndim != 2 or len(state) != F or actions.ndim != 2 or len(actions) == 0:
        raise UserError(f"episode {path} has inconsistent or empty streams: {_fix(path)}")
    if not (np.isfinite(state).all() and np.isfinite(actions).all()):
        raise UserError(f"episode {path} holds NaN/Inf joints: {_fix(path)}")
    steps = np.asarray(raw["frame_step"])
    if steps.min() < 0 or steps.max() >= len(actions):
        raise UserError(f"episode {path}: frame steps run past its actions: {_fix(path)}")
    seed = int(raw["meta"].get("seed", -1))
    actions = actions.astype(np.float32)
    return Episode(
        path,
        seed,
        raw.get("prompt", info.prompt),
        steps,
        raw["rgb"],
        raw["depth"],
        state.astype(np.float32),
        actions,
        kept_steps(actions, creep_speed, info.fps),
        str(raw["meta"].get("code_revision", "unrecorded")),
    )


def _source(root: str | Path, image_size: int) -> tuple[DatasetInfo, list[tuple[Path, dict]]]:
    """A dataset's info and its episodes (path, streams): a `stack demos` folder, or a
    LeRobot v3 dataset as `lerobot:PATH` (read whole, frames letterboxed to the policy's)."""
    root = str(root)
    if root.startswith(LEROBOT):
        src = read_lerobot(root[len(LEROBOT) :], image_size)
        return src.info, [(src.root / f"episode {i}", raw) for i, raw in enumerate(src.episodes)]
    info = DatasetInfo.read(Path(root))
    paths = complete_episodes(Path(root))
    if not paths:
        raise UserError(f"{root} holds no complete episode: run `stack demos --out {root}` first")
    return info, [(p, _read_episode(p)) for p in paths]


class DemoData:
    """Every frame of one or more datasets; `batch(ids)` gathers a training batch."""

    def __init__(
        self,
        roots: list[str | Path],
        cameras: tuple[str, ...],
        image_size: int,
        horizon: int,
        state_dim: int,
        action_dim: int,
        use_depth: bool,
        stream: str = "action",
        creep_speed: float = 0.0,
    ) -> None:
        """`creep_speed` (rad/s, gripper units/s): commands that move slower are cut
        from the chunks (`kept_steps`); 0 keeps them."""
        if stream not in ("action", "target"):
            raise UserError(f"action stream '{stream}' is not one of action, target")
        self.cameras, self.horizon, self.use_depth = tuple(cameras), horizon, use_depth
        self.infos: list[DatasetInfo] = []
        self.episodes: list[Episode] = []
        self.cam_index: list[list[int]] = []  # per dataset: policy camera -> stored position
        ep_dataset: list[int] = []
        for d, root in enumerate(roots):
            info, raws = _source(root, image_size)
            self._check(Path(root), info, image_size)
            self.infos.append(info)
            self.cam_index.append([info.cameras.index(c) for c in cameras])
            for p, raw in raws:
                ep = _open_episode(p, raw, info, stream, creep_speed)
                if ep.state.shape[1] != state_dim or ep.actions.shape[1] != action_dim:
                    raise UserError(
                        f"episode {p} has {ep.state.shape[1]}-d state / {ep.actions.shape[1]}-d "
                        f"actions, the policy wants {state_dim} / {action_dim}: pick a matching "
                        "policy config"
                    )
                self.episodes.append(ep)
                ep_dataset.append(d)
        self.ep_dataset = np.asarray(ep_dataset)
        lengths = [len(e.frame_step) for e in self.episodes]
        self.ep_of = np.repeat(np.arange(len(self.episodes)), lengths)
        self.frame_of = np.concatenate([np.arange(n) for n in lengths])

    def _check(self, root: Path, info: DatasetInfo, image_size: int) -> None:
        missing = [c for c in self.cameras if c not in info.cameras]
        if missing:
            raise UserError(
                f"{root} has cameras {', '.join(info.cameras)} but the policy takes "
                f"{', '.join(self.cameras)} (missing {', '.join(missing)}): record the dataset "
                "with those cameras or set policy_overrides.cameras to a subset it has"
            )
        if info.image_size != image_size:
            raise UserError(
                f"{root} stores {info.image_size} px frames but the policy takes {image_size} "
                f"px: regenerate with `stack demos --image-size {image_size}` or "
                f"--set policy_overrides.image_size={info.image_size}"
            )

    def __len__(self) -> int:
        return len(self.ep_of)

    # ---- what the checkpoint records
    def stats(self) -> dict:
        """Mean and std (floored) of state over frames and actions over every step."""
        out = {}
        for key, arrays in (
            ("state", [e.state for e in self.episodes]),
            ("actions", [e.actions for e in self.episodes]),
        ):
            x = np.concatenate(arrays).astype(np.float64)
            out[key] = {"mean": x.mean(0).tolist(), "std": np.maximum(x.std(0), STD_FLOOR).tolist()}
        return out

    def split(self, n_val: int) -> tuple[np.ndarray, np.ndarray]:
        """-> (train, validation) sample ids: the last n_val episodes are held out."""
        if n_val and n_val >= len(self.episodes):
            raise UserError(
                f"val_episodes={n_val} leaves no episode to train on (the data has "
                f"{len(self.episodes)}): lower it or record more demos"
            )
        held = np.arange(len(self.episodes) - n_val, len(self.episodes))
        is_val = np.isin(self.ep_of, held)
        return np.flatnonzero(~is_val), np.flatnonzero(is_val)

    def describe(self, ids: np.ndarray | None = None) -> list[dict]:
        """Per dataset: task, prompt, depth model and the seeds of the episodes in `ids`."""
        used = set(range(len(self.episodes))) if ids is None else set(self.ep_of[ids].tolist())
        out = []
        for d, info in enumerate(self.infos):
            mine = [e for i, (e, k) in enumerate(zip(self.episodes, self.ep_dataset, strict=True))
                    if k == d and i in used]
            seeds = sorted(e.seed for e in mine)
            out.append(
                {
                    "task": info.task,
                    "prompt": info.prompt,
                    "depth_noise": info.depth_noise,
                    "perturb": info.perturb,
                    "robot": info.robot,
                    "scene": info.scene,
                    "episodes": len(seeds),
                    "seed_min": seeds[0] if seeds else None,
                    "seed_max": seeds[-1] if seeds else None,
                    "seed_ranges": seed_ranges(seeds),
                    # the commits that made its episodes, with how many each
                    "code_revisions": dict(sorted(Counter(e.code_revision for e in mine).items())),
                }
            )
        return out

    # ---- samples
    def chunk(self, ep: Episode, frame: int) -> np.ndarray:
        k, H = int(ep.frame_step[frame]), self.horizon
        first = int(np.searchsorted(ep.kept, k))  # a frame in a cut: what comes after it
        a = ep.actions[ep.kept[first : first + H]]
        if len(a) == 0:  # in a creep that ends the episode: hold
            a = ep.actions[k : k + 1]
        if len(a) < H:  # past the episode's end the robot holds its last command
            a = np.concatenate([a, np.repeat(a[-1:], H - len(a), axis=0)])
        return a

    def batch(self, ids: np.ndarray) -> dict:
        """A batch in the layout `CoreVLA.loss` takes (CPU tensors, robot units)."""
        rgb: dict[str, list] = {c: [] for c in self.cameras}
        depth: dict[str, list] = {c: [] for c in self.cameras}
        state, actions, valid, prompts = [], [], [], []
        for i in ids:
            e_id, f = int(self.ep_of[i]), int(self.frame_of[i])
            ep, where = self.episodes[e_id], self.cam_index[self.ep_dataset[e_id]]
            frame_rgb = ep.rgb[f]
            for c, j in zip(self.cameras, where, strict=True):
                rgb[c].append(frame_rgb[j])
            if self.use_depth:
                frame_d = ep.depth[f]
                ds = [frame_d[j] for j in where]
                for c, dm in zip(self.cameras, ds, strict=True):
                    depth[c].append(dm)
                valid.append(any(bool(dm.any()) for dm in ds))
            state.append(ep.state[f])
            actions.append(self.chunk(ep, f))
            prompts.append(ep.prompt)
        out = {
            "images": {c: torch.from_numpy(np.stack(v)) for c, v in rgb.items()},
            "state": torch.from_numpy(np.stack(state)),
            "actions": torch.from_numpy(np.stack(actions)),
            "prompt": prompts,
        }
        if self.use_depth:
            out["depth"] = {
                c: torch.from_numpy(np.stack(v).astype(np.float32) * 1e-3) for c, v in depth.items()
            }
            out["depth_valid"] = torch.tensor(valid, dtype=torch.bool)
        return out


def seed_ranges(seeds: list[int]) -> list[list[int]]:
    """[3, 4, 5, 9] -> [[3, 5], [9, 9]]: inclusive runs of consecutive seeds."""
    runs: list[list[int]] = []
    for s in seeds:
        if runs and s == runs[-1][1] + 1:
            runs[-1][1] = s
        else:
            runs.append([s, s])
    return runs


class BatchOrder:
    """Which samples step s trains on: a stream of seeded permutations (one per epoch).

    Stateless in the step, so a resumed run sees exactly the batches the uninterrupted
    run would have, and any number of processes can take their slice of the same batch.
    """

    def __init__(self, n: int, batch: int, seed: int, stream: int = 0) -> None:
        """`stream` > 0: another sequence of permutations for the same seed (one per
        dataset of a mixed batch, stack/train/mix.py); 0 is the single-order stream."""
        self.n, self.batch, self.seed, self.stream = n, batch, seed, stream
        self._epoch, self._perm = -1, np.empty(0, np.int64)

    def _permutation(self, epoch: int) -> np.ndarray:
        if epoch != self._epoch:
            self._epoch = epoch
            key = [self.seed, epoch] if self.stream == 0 else [self.seed, self.stream, epoch]
            self._perm = np.random.default_rng(key).permutation(self.n)
        return self._perm

    def at(self, step: int) -> np.ndarray:
        pos = np.arange(step * self.batch, (step + 1) * self.batch)
        return np.array([self._permutation(int(p // self.n))[p % self.n] for p in pos])
