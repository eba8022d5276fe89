"""The Rerun recorder: a StepSubscriber that writes every stage of an episode to an .rrd.

The loop calls `on_step`, which only enqueues (see writer.py); everything else happens on
the writer thread. DESIGN.md section 6 is the recording contract (entities.py).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from stack.recorder import blueprint
from stack.recorder.images import FramePicker, RecordingConfig
from stack.recorder.provenance import code_revision, package_versions
from stack.recorder.writer import RecordingWriter, WriterSettings
from stack.runtime.step import StepRecord, StepSubscriber


class Recorder(StepSubscriber):
    """Records an episode to `path` (an .rrd) with the stack's review layout as its default.

    `on_problem(kind, detail)` is called once (from the writer thread) if the recorder has
    to stop mid-episode, e.g. on a full disk; the episode is not affected.
    """

    def __init__(
        self,
        path: str | Path,
        settings: WriterSettings | None = None,
        on_problem: Callable[[str, str], None] | None = None,
        images: RecordingConfig | None = None,
        camera_period_s: float = 1 / 30,
    ) -> None:
        self.path = Path(path)
        self.writer = RecordingWriter(self.path, settings, on_problem)
        self.images = images or RecordingConfig()
        self.picker = FramePicker(self.images, camera_period_s)
        self._cameras: tuple[str, ...] = ()

    def start(self, meta: dict[str, Any]) -> None:
        self._cameras = tuple(meta.get("cameras") or blueprint.DEFAULT_CAMERAS)
        layout = blueprint.build(
            meta.get("cameras") or blueprint.DEFAULT_CAMERAS, meta.get("joint_names"),
            kept=self.images.image_cameras,
        )
        provenance = {
            "code_revision": meta.get("code_revision") or code_revision(),
            "packages": meta.get("package_versions") or package_versions(),
        }
        self.writer.open(meta, layout, provenance)

    def on_step(self, rec: StepRecord) -> None:
        # Here, on the loop's thread: the twin can make a frame's pixels only in its step.
        self.writer.submit(rec, self.picker.pick(rec.obs))

    def cameras_due(self, stamp: float, coming: Mapping[str, float]) -> set[str]:
        """The cameras whose frame stamped `stamp` would be kept (a FrameReader)."""
        return self.picker.cameras_due(stamp, self._cameras, coming)

    def finish(self, summary: dict[str, Any]) -> None:
        self.writer.close(summary)

    @property
    def status(self) -> dict[str, Any]:
        """{path, seen, written, light, dropped, error}: what the recording holds."""
        return self.writer.status
