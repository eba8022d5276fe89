"""Reading a recording back (rerun's catalog reader): for tests, tools and offline checks."""

from __future__ import annotations

import tempfile
import warnings
from pathlib import Path

import pyarrow as pa
from rerun.chunk import ChunkStore, RrdReader

from stack.recorder import entities as E
from stack.recorder.repair import complete_length


class Recording:
    """One .rrd: its data store, its blueprints, and rows per entity on a timeline."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        # A file cut short by a kill may end in a torn message, which the reader refuses:
        # read its complete prefix. stream().collect() also reads a file without footer.
        keep = complete_length(self.path)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "no footer/manifest": expected after a crash
            if keep is None or keep == self.path.stat().st_size:
                self._load(self.path)
            else:
                with tempfile.TemporaryDirectory() as tmp:
                    part = Path(tmp) / self.path.name
                    with self.path.open("rb") as src, part.open("wb") as dst:
                        dst.write(src.read(keep))
                    self._load(part)
        self.torn_bytes = 0 if keep is None else self.path.stat().st_size - keep

    def _load(self, path: Path) -> None:
        reader = RrdReader(path)
        self.blueprints = reader.blueprints()
        self.store: ChunkStore = reader.stream().collect()

    def entity_paths(self) -> set[str]:
        return {str(p) for p in self.store.schema().entity_paths()}

    def table(self, entity: str, index: str | None = E.STEP) -> pa.Table:
        """The rows of `entity` (and nothing else) on `index`; None gives its static data."""
        return self.store.reader(index=index, contents=entity).to_arrow_table()

    def column(self, entity: str, component: str, index: str | None = E.STEP) -> list:
        """One component's values per row where present (cleared rows are left out)."""
        # e.g. column("/robot/joints/command", "Scalars:scalars")
        t = self.table(entity, index)
        name = f"{entity}:{component}"
        if name not in t.column_names:
            return []
        return [v for v in t.column(name).to_pylist() if _present(v)]

    def steps(self, entity: str, component: str) -> list[int]:
        """The `step` of each row of one component."""
        t = self.table(entity, E.STEP)
        name = f"{entity}:{component}"
        if name not in t.column_names:
            return []
        values = t.column(name).to_pylist()
        steps = t.column(E.STEP).to_pylist()
        return [s for s, v in zip(steps, values, strict=True) if _present(v)]


def _present(v: object) -> bool:
    """A row holds a value: not null, and not the empty list a Clear leaves behind."""
    return v is not None and v != []
