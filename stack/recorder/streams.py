"""Opening a recording's file with its blueprint, and freeing both afterwards.

Rerun 0.41 keeps every RecordingStream's native side (a batcher thread, a stream thread
and their buffers) until `flush_and_cleanup_orphaned_recordings`, and the blueprint
stream that `save(default_blueprint=...)` makes inside itself is never released at all
(rerun-io/rerun#2116): a process recording episode after episode grew by four threads
and ~15 MB each. Here the blueprint goes through a stream this module owns and
disconnects, and `release` drops a finished recording: a soak stays flat.

The calls below are Rerun's own, some of them below its public API (`rerun_bindings`,
`RecordingStream._from_native`); rerun-sdk is pinned (pyproject.toml), and
tests/stack/recorder/test_streams.py checks that nothing grows.
"""

from __future__ import annotations

from pathlib import Path

import rerun as rr
import rerun.blueprint as rrb
import rerun_bindings as bindings
from rerun.recording_stream import RecordingStream


def save(stream: rr.RecordingStream, path: Path, blueprint: rrb.Blueprint,
         application_id: str) -> None:
    """`stream.save(path, default_blueprint=blueprint)`, leaving no blueprint stream
    behind. RuntimeError when the file cannot be created (as `save`)."""
    bp_stream = RecordingStream._from_native(bindings.new_blueprint(
        application_id=application_id, make_default=False, make_thread_default=False,
        default_enabled=True))
    try:
        bp_stream.set_time("blueprint", sequence=0)
        blueprint._log_to_stream(bp_stream)
        storage = bp_stream.memory_recording().storage
        bindings.save(path=str(path), default_blueprint=storage,
                      recording=stream.to_native(), write_footer=True)
    finally:
        bp_stream.disconnect()
        del bp_stream
        bindings.flush_and_cleanup_orphaned_recordings()


def release() -> None:
    """Free the native side of every recording no Python object refers to any more (call
    after a finished recording's stream is dropped)."""
    bindings.flush_and_cleanup_orphaned_recordings()
