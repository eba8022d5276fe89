"""Recording episodes to Rerun (.rrd) with the stack's review layout."""

from stack.recorder.images import RecordingConfig
from stack.recorder.recorder import Recorder
from stack.recorder.writer import WriterSettings

__all__ = ["Recorder", "RecordingConfig", "WriterSettings"]
