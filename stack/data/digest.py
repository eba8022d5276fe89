"""A dataset's content digest, for a checkpoint's provenance: which bytes it trained on.

The SHA-256 of a manifest, one `<sha256 of the file>  <path relative to the dataset>`
line per file in path order (the format `sha256sum` prints), over the files training
reads: a `stack demos` folder's dataset.json and every file of its complete episodes
(those with meta.json; one still being written is not read), or every file of a
LeRobot folder. So it can be checked without this code:

    cd DIR && sha256sum dataset.json episodes/*/* | sha256sum     # all episodes complete

Reading every byte costs about 4 s per GB on this VM under load, once per `stack train`.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from stack.data.dataset import complete_episodes

CHUNK = 1 << 20


def _file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as f:
        while block := f.read(CHUNK):
            h.update(block)
    return h.hexdigest()


def dataset_files(root: Path, lerobot: bool, episodes: list[Path] | None = None) -> list[Path]:
    """The files a training run reads from `root`, in manifest order; `episodes`: the
    episode folders it opened (default: the complete ones now), so an episode completed
    by a `stack demos` still running is not counted unless it was read."""
    if lerobot:
        return sorted(p for p in root.rglob("*") if p.is_file())
    files = [root / "dataset.json"]
    for ep in complete_episodes(root) if episodes is None else episodes:
        files += sorted(p for p in ep.iterdir() if p.is_file())
    return sorted(files)


def dataset_digest(root: Path, lerobot: bool = False,
                   episodes: list[Path] | None = None) -> dict:
    """-> {"sha256", "files", "bytes"} of the manifest described above."""
    root = Path(root)
    files = dataset_files(root, lerobot, episodes)
    manifest = "".join(f"{_file_sha256(p)}  {p.relative_to(root).as_posix()}\n" for p in files)
    return {"sha256": hashlib.sha256(manifest.encode()).hexdigest(), "files": len(files),
            "bytes": sum(p.stat().st_size for p in files)}
