"""How one episode becomes Rerun data: the static part once, each StepRecord, the summary.

Runs on the writer thread only (the control loop never waits for it). Dense per-step
values go through a ColumnBuffer; sparse ones (chunks, events, state changes) are
logged as they come.
"""

from __future__ import annotations

import json
from typing import Any

import cv2
import numpy as np
import rerun as rr

from stack.recorder import entities as E
from stack.recorder.columns import ColumnBuffer
from stack.recorder.images import Frames
from stack.recorder.robot3d import Robot3D
from stack.runtime.step import ChunkEvent, StepRecord

STAGE_COLORS = {  # measured: what happened; command: what was sent; the rest: on the way
    "measured": (230, 230, 230),
    "policy": (66, 135, 245),
    "limited": (245, 166, 35),
    "command": (80, 200, 120),
}
EVENT_LEVELS = {
    "abort": "ERROR",
    "guard_nan": "ERROR",
    "link_lost": "ERROR",
    "recorder_stopped": "ERROR",
    "resume": "INFO",
    "z_mod_on": "INFO",
}
JPEG_QUALITY = 85


class StepLogger:
    def __init__(self, stream: rr.RecordingStream, jpeg_quality: int = JPEG_QUALITY) -> None:
        self.stream = stream
        self.buf = ColumnBuffer(stream)
        self.jpeg = [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)]
        self.robot: Robot3D | None = None
        self.states: dict[str, str] = {}  # entity -> last logged state (log changes only)
        self.stamps: dict[str, float | None] = {}  # camera entity -> stamp logged (None: cleared)
        self.routing_styled = False
        self.usage: list[np.ndarray] = []  # per traced chunk: dispatches [layer, expert]
        self.num_tokens: int | None = None
        self.joint_names: list[str] = []

    # --- once -----------------------------------------------------------------------------
    def start(self, meta: dict[str, Any], provenance: dict[str, Any]) -> None:
        s = self.stream
        plain = {k: v for k, v in meta.items() if k != "model"}
        s.send_recording_name(
            f"{meta.get('task', 'episode')} · {meta.get('policy', '?')} · seed {meta.get('seed')}"
        )
        s.send_property(
            "episode",
            rr.AnyValues(**{k: _text(plain.get(k)) for k in ("robot", "task", "policy", "seed")},
                         **{k: _text(v) for k, v in provenance.items() if k != "packages"}),
        )
        if provenance.get("packages"):
            s.send_property("packages", rr.AnyValues(**provenance["packages"]))
        doc = {"provenance": provenance, **plain}
        s.log(E.META_CONFIG, rr.TextDocument(_markdown_json("Episode", doc),
                                             media_type="text/markdown"), static=True)
        names = [str(n) for n in meta.get("joint_names") or [f"joint{i}" for i in range(14)]]
        for stage in E.JOINT_STAGES:
            s.log(
                E.joints(stage),
                rr.SeriesLines(
                    names=names,
                    colors=[STAGE_COLORS[stage]] * len(names),
                    widths=[2.5 if stage == "measured" else 1.5] * len(names),
                ),
                static=True,
            )
        self.joint_names = names
        for name in names:
            s.log(
                E.joint(name),
                rr.SeriesLines(
                    names=list(E.JOINT_STAGES),
                    colors=[STAGE_COLORS[st] for st in E.JOINT_STAGES],
                    widths=[2.5 if st == "measured" else 1.5 for st in E.JOINT_STAGES],
                ),
                static=True,
            )
        s.log(E.Z_MOD, rr.SeriesLines(names=["z_mod"], colors=[(200, 80, 200)], widths=[2.0]),
              static=True)
        s.log(E.CHUNK_LATENCY, rr.SeriesPoints(names=["inference latency (ms)"], marker_sizes=3),
              static=True)
        s.log(E.CLOTH, rr.Points3D.from_fields(radii=0.004, colors=(220, 60, 60)), static=True)
        model = meta.get("model")
        if model is not None:
            self.robot = Robot3D(model)
            self.robot.log_static(s)
            self.buf.custom("poses", self.robot.send_poses)
        self.num_tokens = meta.get("num_action_tokens")
        s.set_time(E.STEP, sequence=0)
        s.set_time(E.SIM_TIME, duration=0.0)
        s.log(E.SAFETY_EVENTS, rr.TextLog(
            f"episode start: {meta.get('task')} with {meta.get('policy')}, seed {meta.get('seed')}",
            level="INFO"))

    # --- each step ------------------------------------------------------------------------
    def add(self, rec: StepRecord, frames: Frames, *, full: bool = True) -> None:
        """Log one step and the camera frames kept with it; `full=False` (under pressure)
        keeps joints, health and events only."""
        s, b, step, t = self.stream, self.buf, int(rec.step), float(rec.t)
        s.set_time(E.STEP, sequence=step)
        s.set_time(E.SIM_TIME, duration=t)
        stages = np.stack([_vec(getattr(rec, f"q_{stage}")) for stage in E.JOINT_STAGES])
        for k, stage in enumerate(E.JOINT_STAGES):
            b.add(E.joints(stage), "scalars", step, t, stages[k])
        for i, name in enumerate(self.joint_names[: stages.shape[1]]):
            b.add(E.joint(name), "scalars", step, t, stages[:, i])
        b.add(E.Z_MOD, "scalars", step, t, np.array([float(rec.z_mod)]))
        if rec.lateness_s is not None:
            b.add(E.LOOP_LATENESS, "scalars", step, t, np.array([1000.0 * rec.lateness_s]))
        self._state(E.Z_MOD, "depth on" if rec.z_mod else "depth off")
        for sensor, h in rec.health.items():
            if "score" in h:
                b.add(E.health(sensor), "scalars", step, t, np.array([float(h["score"])]))
            if "state" in h:
                self._state(E.health(sensor), str(h["state"]))
        for ev in rec.events:
            text = f"{ev.kind}: {ev.detail}" if ev.detail else ev.kind
            s.log(E.SAFETY_EVENTS, rr.TextLog(text, level=EVENT_LEVELS.get(ev.kind, "WARN")))
        for name, done in rec.subgoals.items():
            self._state(E.subgoal(name), "done" if done else "pending")
        if rec.chunk is not None:
            self._chunk(rec.chunk)
        if not full:
            return
        # At the step it was sent: its chunk arrives steps later, a policy beside the loop
        # computing meanwhile (logged with the chunk, the twin's were never logged).
        self._policy_input(rec.policy_input)
        for (cam, stream), (image, stamp) in frames.items():
            self._frame(E.cam_rgb(cam) if stream == "rgb" else E.cam_depth(cam), image, stamp,
                        "jpeg" if stream == "rgb" else "depth_mm", step, t)
        self._ground_truth(rec, step, t)

    def send(self) -> None:
        self.buf.send()

    def note(self, kind: str, detail: str) -> None:
        """A recorder event in the episode's own event log (e.g. frames dropped)."""
        self.stream.log(E.SAFETY_EVENTS, rr.TextLog(f"{kind}: {detail}",
                                                    level=EVENT_LEVELS.get(kind, "WARN")))

    def finish(self, summary: dict[str, Any]) -> None:
        self.buf.send()
        self._routing_over_time()
        if summary:
            end = summary.get("end_reason", "done")
            self.stream.log(E.SAFETY_EVENTS, rr.TextLog(
                f"episode end: {end}, score {summary.get('score')}, "
                f"success {summary.get('success')}", level="INFO"))
        self.stream.log(E.META_SUMMARY, rr.TextDocument(_markdown_json("Summary", summary),
                                                        media_type="text/markdown"), static=True)

    # --- parts ----------------------------------------------------------------------------
    def _frame(self, at: str, image: np.ndarray | None, stamp: float, kind: str, step: int,
               t: float) -> None:
        # A kept frame is logged once, at the step it arrived; between frames the viewer
        # holds it, as the robot did. A dropout is logged as a Clear, so it shows blank
        # rather than a stale frame. A stream never kept gets no entity at all.
        if image is None:
            if self.stamps.get(at) is not None:  # lost: clear it once
                self.stream.log(at, rr.Clear(recursive=False))
            self.stamps[at] = None
        elif self.stamps.get(at) != stamp:
            data = self._jpeg(image) if kind == "jpeg" else _depth_mm(image)
            self.buf.add(at, kind, step, t, data)
            self.stamps[at] = stamp

    def _jpeg(self, rgb: np.ndarray) -> bytes:
        bgr = cv2.cvtColor(np.ascontiguousarray(rgb, dtype=np.uint8), cv2.COLOR_RGB2BGR)
        ok, enc = cv2.imencode(".jpg", bgr, self.jpeg)
        if not ok:
            raise ValueError("OpenCV could not JPEG-encode a camera frame")
        return enc.tobytes()

    def _chunk(self, chunk: ChunkEvent) -> None:
        s = self.stream
        actions = np.asarray(chunk.actions, dtype=np.float32)
        s.log(
            E.CHUNK,
            rr.Tensor(actions, dim_names=["step", "joint"]),
            rr.AnyValues(
                latency_s=float(chunk.latency_s),
                obs_step=int(chunk.obs_step),
                usable_step=int(chunk.usable_step),
            ),
        )
        s.log(E.CHUNK_LATENCY, rr.Scalars(1e3 * float(chunk.latency_s)))
        if self.robot is not None and np.isfinite(actions).all():
            paths = self.robot.chunk_paths(actions)
            if paths is not None:
                s.log(E.CHUNK_PATHS, paths)
        if chunk.routing:
            self._routing(chunk.routing)
        if chunk.routing_trace and chunk.routing_trace.get("layers"):
            self._trace(chunk.routing_trace)

    def _policy_input(self, policy_input: dict | None) -> None:
        for cam, img in ((policy_input or {}).get("images") or {}).items():
            if isinstance(img, np.ndarray) and img.ndim == 3 and img.dtype == np.uint8:
                self.stream.log(E.policy_input_rgb(cam),
                                rr.EncodedImage(contents=self._jpeg(img), media_type="image/jpeg"))

    def _routing(self, routing: list[dict[str, Any]]) -> None:
        """Expert utilization [layer, expert] and the token-selection map [layer, token]."""
        s = self.stream
        n_exp = max(int(r["n_general"]) + int(r["n_modality"]) for r in routing)
        n_tok = self.num_tokens or 1 + max(
            (int(np.max(r["selected"])) for r in routing if len(r["selected"])), default=0
        )
        use = np.zeros((len(routing), n_exp), np.float32)
        tokens = np.zeros((len(routing), n_tok), np.float32)
        share = np.zeros(len(routing))
        for i, r in enumerate(routing):
            sel = np.asarray(r["selected"], dtype=np.int64)
            exp = np.asarray(r["experts"], dtype=np.int64)
            np.add.at(use[i], exp, 1.0)
            keep = sel < n_tok
            tokens[i, sel[keep]] = exp[keep] + 1
            share[i] = float(np.mean(exp >= int(r["n_general"]))) if len(exp) else 0.0
        s.log(E.ROUTING_EXPERTS, rr.Tensor(use, dim_names=["layer", "expert"]))
        s.log(E.ROUTING_TOKENS, rr.Tensor(tokens, dim_names=["layer", "token"]))
        if not self.routing_styled:
            names = [f"layer {int(r['layer'])}" for r in routing]
            s.log(E.ROUTING_MODALITY_SHARE, rr.SeriesLines(names=names), static=True)
            self.routing_styled = True
        s.log(E.ROUTING_MODALITY_SHARE, rr.Scalars(share))

    def _trace(self, trace: dict[str, Any]) -> None:
        """Every Euler step and draw of one chunk, stacked over its CoRE layers."""
        s, layers = self.stream, trace["layers"]
        n_exp = int(trace["n_general"]) + int(trace["n_modality"])
        if not self.usage:  # once: which DiT layers, and how the experts divide
            s.log(E.TRACE_LAYERS, rr.Tensor(np.array([int(x["layer"]) for x in layers],
                                                     np.int16), dim_names=["layer"]),
                  static=True)
            s.log(E.TRACE_SPLIT, rr.Tensor(np.array([trace["n_general"], trace["n_modality"]],
                                                    np.int16), dim_names=["kind"]),
                  static=True)
        dims = ["layer", "step", "draw", "slot"]
        experts = np.stack([x["experts"] for x in layers])
        s.log(E.TRACE_SELECTED, rr.Tensor(np.stack([x["selected"] for x in layers]),
                                          dim_names=dims))
        s.log(E.TRACE_EXPERTS, rr.Tensor(experts, dim_names=dims))
        s.log(E.TRACE_GATE, rr.Tensor(np.stack([x["gate"] for x in layers]), dim_names=dims))
        s.log(E.TRACE_SCORES, rr.Tensor(np.stack([x["p"] for x in layers]),
                                        dim_names=["layer", "step", "draw", "token"]))
        s.log(E.TRACE_Z_MOD, rr.Scalars(float(trace["z_mod"])))
        use = np.zeros((len(layers), n_exp), np.float32)
        for i, e in enumerate(experts):
            use[i] = np.bincount(e.reshape(-1).astype(np.int64), minlength=n_exp)[:n_exp]
        self.usage.append(use)

    def _routing_over_time(self) -> None:
        """The experts x time heatmaps (static): each chunk's share of dispatches per
        expert, per CoRE layer and over all of them (the paper's timeline figure)."""
        if not self.usage:
            return
        use = np.stack(self.usage, axis=-1)  # [layer, expert, chunk]
        per_layer = use / np.maximum(use.sum(axis=1, keepdims=True), 1.0)
        total = use.sum(axis=0)
        self.stream.log(E.OVER_TIME_LAYERS, rr.Tensor(per_layer, dim_names=["layer", "expert",
                                                                              "chunk"]),
                        static=True)
        self.stream.log(E.OVER_TIME_ALL, rr.Tensor(
            total / np.maximum(total.sum(axis=0, keepdims=True), 1.0),
            dim_names=["expert", "chunk"]), static=True)

    def _ground_truth(self, rec: StepRecord, step: int, t: float) -> None:
        gt = rec.ground_truth
        if self.robot is not None:
            self.robot.add_step(self.buf, step, t, np.asarray(rec.q_measured), gt)
        for key, value in gt.items():
            if key.startswith(("bodies/", "robot/")):
                continue  # the 3D robot, and joints already logged
            v = np.asarray(value, dtype=np.float32)
            if key.startswith("objects/") and key.endswith("/pose") and v.shape == (7,):
                name = key[len("objects/") : -len("/pose")]
                q = v[3:]
                self.buf.add(E.twin_object(name), "transform", step, t,
                             (v[:3], np.array([q[1], q[2], q[3], q[0]], np.float32)))
            elif key == "cloth/vertices" and v.ndim == 2 and v.shape[1] == 3:
                self.buf.add(E.CLOTH, "points", step, t, v)
            elif v.size == 1:  # a named scalar of the task (e.g. a fold distance)
                self.buf.add(f"{E.TWIN}/{key}", "scalars", step, t, v.reshape(-1))
            # other arrays (velocities, rest shapes, grid sizes) are the scorer's business

    def _state(self, path: str, state: str) -> None:
        if self.states.get(path) != state:
            self.states[path] = state
            self.stream.log(path, rr.StateChange(state=[state]))


def _vec(q: Any) -> np.ndarray:
    return np.asarray(q, dtype=np.float64).reshape(-1)


def _depth_mm(depth: np.ndarray) -> tuple[bytes, tuple[int, int]]:
    """Metres (0/NaN = no reading) -> uint16 millimetres, the cheap lossless form to log."""
    # One saturating pass in OpenCV: rounds, clamps negatives to 0 and NaN/inf/far to 65535.
    mm = cv2.multiply(np.asarray(depth, dtype=np.float32), 1000.0, dtype=cv2.CV_16U)
    mm[mm == 65535] = 0  # NaN, inf and beyond 65 m: no reading
    return mm.tobytes(), mm.shape[:2]


def _text(v: Any) -> str:
    return v if isinstance(v, str) else json.dumps(v, default=str)


def _markdown_json(title: str, doc: dict[str, Any]) -> str:
    body = json.dumps(doc, indent=2, default=_plain, sort_keys=False)
    return f"# {title}\n\n```json\n{body}\n```\n"


def _plain(v: Any) -> Any:
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    return str(v)
