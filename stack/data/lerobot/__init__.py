"""LeRobot dataset v3: our demonstrations out (`export.py`) and LeRobot datasets in
(`reader.py`), written and read with pyarrow and PyAV (`video.py`); `layout.py` is the
one home of the v3 file layout and of the ALOHA feature names."""
