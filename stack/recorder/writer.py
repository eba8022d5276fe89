"""The recording's file and its writer thread: the control loop only ever enqueues.

- Bounded: at most `max_frames` full steps (images and all) wait in the queue. Past that,
  a step is kept light (joints, health, events, chunks; no images or ground truth), and
  past `max_light` more it is dropped. Both are counted and reported in the recording,
  in `status` and on stderr.
- Flushed every `flush_interval_s` of wall time, so a crash or SIGKILL leaves a readable
  file up to the last flush (the footer is written only on a clean close).
- A write failure mid-episode (disk full, file gone) stops the recorder with one clear
  message; the episode goes on. A file that cannot be created is a UserError at start.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import os
import resource
import shutil
import threading
import time
import uuid
from collections import deque
from collections.abc import Callable
from pathlib import Path
from typing import Any

import rerun as rr

from stack.errors import UserError
from stack.recorder import streams
from stack.recorder.images import Frames
from stack.recorder.repair import cut_torn_tail
from stack.recorder.step_log import StepLogger
from stack.runtime.step import StepRecord

log = logging.getLogger("stack.recorder")
APPLICATION_ID = "core_vla_stack"  # the blueprint belongs to this application id
DETACH_TIMEOUT_S = 3.0


@dataclasses.dataclass
class WriterSettings:
    max_frames: int = 32  # full steps waiting (~1 MB each at 3 x 224^2 RGB + depth)
    max_light: int = 4096  # light steps waiting beyond that
    batch_steps: int = 25  # per-step values are sent as columns every this many steps
    flush_interval_s: float = 0.5  # wall time between flushes to the OS
    flush_timeout_s: float = 5.0  # a flush that takes longer is a failed write
    close_timeout_s: float = 60.0
    jpeg_quality: int = 85


class RecordingWriter:
    def __init__(
        self,
        path: str | Path,
        settings: WriterSettings | None = None,
        on_problem: Callable[[str, str], None] | None = None,
    ) -> None:
        self.path = Path(path)
        self.settings = settings or WriterSettings()
        self.on_problem = on_problem
        self._queue: deque[tuple[str, Any]] = deque()
        self._cond = threading.Condition()
        self._full_waiting = 0
        self._closing = False
        self._thread: threading.Thread | None = None
        self.stream: rr.RecordingStream | None = None
        self.logger: StepLogger | None = None
        self.error: str | None = None
        # seen: handed over; written: logged; flushed: written and on disk at the last flush;
        # light: kept without images under pressure; dropped: not recorded at all.
        self.counts = {"seen": 0, "written": 0, "flushed": 0, "light": 0, "dropped": 0}
        self.step_wall_s = 0.0  # writer-thread time spent on steps (wall and CPU), for the bench
        self.step_cpu_s = 0.0

    # --- loop thread ----------------------------------------------------------------------
    def open(self, meta: dict[str, Any], blueprint: Any, provenance: dict[str, Any]) -> None:
        """Create the file (a UserError if it cannot be) and start the writer thread."""
        _check_writable(self.path)
        self.stream = rr.RecordingStream(
            APPLICATION_ID, recording_id=str(uuid.uuid4()), send_properties=True
        )
        try:
            streams.save(self.stream, self.path, blueprint, APPLICATION_ID)
        except RuntimeError as e:
            raise UserError(f"cannot write the recording {self.path}: {_cause(self.path, e)}; "
                            "pass --out to a writable folder with free space") from None
        self.logger = StepLogger(self.stream, jpeg_quality=self.settings.jpeg_quality)
        self._queue.append(("start", (meta, provenance)))
        self._thread = threading.Thread(target=self._run, name="recorder", daemon=True)
        self._thread.start()

    def submit(self, rec: StepRecord, frames: Frames | None = None) -> None:
        """Hand over one step and the camera frames to keep with it (images.FramePicker);
        never blocks (the loop's arrays must not be mutated after)."""
        frames = frames or {}
        s = self.settings
        with self._cond:
            self.counts["seen"] += 1
            if self.error is not None or self._closing:
                self.counts["dropped"] += 1
                return
            if self._full_waiting < s.max_frames:
                self._queue.append(("step", (rec, frames)))
                self._full_waiting += 1
            elif len(self._queue) < s.max_frames + s.max_light:
                light = dataclasses.replace(rec, ground_truth={}, policy_input=None)
                self._queue.append(("light", (light, {})))
                self.counts["light"] += 1
            else:
                self.counts["dropped"] += 1
                return
            self._cond.notify()

    def close(self, summary: dict[str, Any]) -> dict[str, Any]:
        """Drain, write the summary and the footer; returns `status`."""
        if self._thread is None:
            return self.status
        with self._cond:
            self._queue.append(("finish", summary))
            self._closing = True
            self._cond.notify()
        self._thread.join(self.settings.close_timeout_s)
        if self._thread.is_alive():
            self._fail(f"the writer did not finish within {self.settings.close_timeout_s:.0f} s")
        elif self.error is None:  # finished well: let Rerun free the stream's threads
            self.stream = self.logger = None  # (a broken sink would hang the release's flush)
            streams.release()
        self._thread = None
        return self.status

    @property
    def status(self) -> dict[str, Any]:
        return {"path": str(self.path), **self.counts, "error": self.error}

    # --- writer thread --------------------------------------------------------------------
    def _run(self) -> None:
        s, logger = self.settings, self.logger
        assert logger is not None and self.stream is not None
        last_flush = time.monotonic()
        pending = 0
        while True:
            with self._cond:
                while not self._queue:
                    self._cond.wait(timeout=s.flush_interval_s)
                    if not self._queue and pending:
                        break
                kind, item = self._queue.popleft() if self._queue else ("flush", None)
                if kind == "step":
                    self._full_waiting -= 1
            if self.error is not None:
                if kind == "finish":
                    return
                continue  # stopped: discard what is left
            written = False
            try:
                t0, c0 = time.perf_counter(), time.thread_time()
                if kind == "start":
                    logger.start(*item)
                elif kind in ("step", "light"):
                    logger.add(*item, full=kind == "step")
                    self.counts["written"] += 1
                    written = True
                    pending += 1
                    if pending >= s.batch_steps:
                        logger.send()
                        pending = 0
                elif kind == "finish":
                    self._finish(item)
                    return
                if time.monotonic() - last_flush >= s.flush_interval_s:
                    logger.send()
                    pending = 0
                    self.stream.flush(timeout_sec=s.flush_timeout_s)
                    self.counts["flushed"] = self.counts["written"]
                    last_flush = time.monotonic()
                if kind != "start":
                    self.step_wall_s += time.perf_counter() - t0
                    self.step_cpu_s += time.thread_time() - c0
            except Exception as e:  # noqa: BLE001 - any failure stops the recorder, not the robot
                if kind in ("step", "light") and not written:
                    self.counts["dropped"] += 1
                self._fail(_cause(self.path, e))
                if kind == "finish":
                    return

    def _finish(self, summary: dict[str, Any]) -> None:
        logger, stream, c = self.logger, self.stream, self.counts
        assert logger is not None and stream is not None
        if c["light"] or c["dropped"]:
            detail = (f"under load {c['light']} of {c['seen']} steps were kept without images "
                      f"and {c['dropped']} dropped")
            logger.note("recorder_pressure", detail)
            log.warning("recorder: %s (%s)", detail, self.path)
        logger.finish(summary)
        stream.flush(timeout_sec=self.settings.flush_timeout_s)
        stream.disconnect()  # finalizes the file: writes the footer
        c["flushed"] = c["written"]

    def _fail(self, reason: str) -> None:
        with self._cond:
            if self.error is not None:
                return
            self.error = reason
            self.counts["dropped"] += sum(k in ("step", "light") for k, _ in self._queue)
            finish = [item for item in self._queue if item[0] == "finish"]
            self._queue.clear()
            self._queue.extend(finish)  # close() still waits for the thread to end
            self._full_waiting = 0
        cut = self._close_broken()
        kept = f"; the file holds the first {self.counts['flushed']} steps" if cut >= 0 else ""
        msg = (f"recorder stopped writing {self.path} after {self.counts['written']} steps: "
               f"{reason}{kept}; the episode goes on without recording")
        log.error(msg)
        if self.on_problem is not None:
            self.on_problem("recorder_stopped", msg)


    def _close_broken(self) -> int:
        """Detach the failed sink, then cut a torn last message; -1 if that was not possible.

        Detaching flushes the old sink, which can hang on a stalled disk: it gets a few
        seconds on a thread of its own. Readers cope with a torn tail either way
        (readback.py, the viewer), so this only tidies the file.
        """
        stream = self.stream
        if stream is None:
            return -1
        detach = threading.Thread(target=_quietly, args=(stream.disconnect,), daemon=True)
        detach.start()
        detach.join(DETACH_TIMEOUT_S)
        if detach.is_alive():
            # The broken sink will never drain: without this, Rerun's exit hook would wait
            # on it and the process would hang after the episode has finished.
            rr.unregister_shutdown()
            return -1
        try:
            return cut_torn_tail(self.path)
        except (OSError, ValueError):
            return -1


def _quietly(fn: Callable[[], None]) -> None:
    with contextlib.suppress(Exception):  # the sink is already broken; we only detach it
        fn()


def _check_writable(path: Path) -> None:
    folder = path.parent
    if path.suffix != ".rrd":
        raise UserError(f"a recording path must end in .rrd, not {path.name!r}")
    if not folder.is_dir():
        raise UserError(f"the recording folder {folder} does not exist; create it or pass --out")
    if not os.access(folder, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise UserError(f"no permission to write {path}; pass --out to a folder you can write")


def _cause(path: Path, e: BaseException) -> str:
    """Name the likely cause of a failed write; the raw message says less to a user."""
    try:
        if shutil.disk_usage(path.parent).free < 1 << 20:
            return "no space left on device (free some disk space)"
    except OSError:
        pass
    text = str(e).splitlines()[0] if str(e) else type(e).__name__
    if "os error 28" in text or "No space" in text:
        return "no space left on device (free some disk space)"
    if "os error 13" in text or "Permission denied" in text:
        return "permission denied"
    if "os error 27" in text or "File too large" in text:
        return "file size limit reached (ulimit -f)"
    limit = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
    if limit != resource.RLIM_INFINITY and path.exists() and path.stat().st_size >= limit - 65536:
        return f"file size limit reached ({limit} bytes, ulimit -f)"
    if "timed out" in text:
        return "writing to disk stalled (disk full or unresponsive?)"
    if "shut down prematurely" in text:
        return "the file writer failed (disk full, file-size limit or the disk went away)"
    return text
