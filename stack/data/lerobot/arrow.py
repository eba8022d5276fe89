"""numpy <-> Arrow in the types Hugging Face `datasets` reads LeRobot features as:
a scalar per row, a vector as a fixed-size list (`Sequence(length=n)`), a matrix as a
list of lists (`Array2D`'s storage)."""

from __future__ import annotations

import json

import numpy as np
import pyarrow as pa


def column(x: np.ndarray) -> pa.Array:
    """[N] -> scalars, [N, n] -> fixed-size lists, [N, a, b] -> lists of lists."""
    x = np.ascontiguousarray(x)
    if x.ndim == 1:
        return pa.array(x)
    if x.ndim == 2:
        return pa.FixedSizeListArray.from_arrays(pa.array(x.reshape(-1)), x.shape[1])
    if x.ndim == 3:
        n, a, b = x.shape
        inner = pa.ListArray.from_arrays(
            pa.array(np.arange(0, n * a * b + 1, b, dtype=np.int32)), pa.array(x.reshape(-1))
        )
        return pa.ListArray.from_arrays(pa.array(np.arange(0, n * a + 1, a, dtype=np.int32)), inner)
    raise ValueError(f"no Arrow layout for a {x.ndim}-d column")


def to_numpy(col: pa.ChunkedArray | pa.Array, shape: tuple[int, ...], dtype: str) -> np.ndarray:
    """The inverse of `column`: rows of `shape` (a feature's shape; [1] is a scalar)."""
    arr = col.combine_chunks() if isinstance(col, pa.ChunkedArray) else col
    n = len(arr)
    while pa.types.is_list(arr.type) or pa.types.is_fixed_size_list(arr.type) \
            or pa.types.is_large_list(arr.type):
        arr = arr.flatten()
    flat = arr.to_numpy(zero_copy_only=False).astype(dtype, copy=False)
    rows = () if tuple(shape) == (1,) else tuple(shape)
    if flat.size != n * int(np.prod(rows, dtype=np.int64)):
        raise ValueError(f"{flat.size} values do not make {n} rows of shape {list(shape)}")
    return flat.reshape((n, *rows))


def tasks_table(tasks: list[str]) -> pa.Table:
    """meta/tasks.parquet: the task strings as the pandas index (LeRobot reads a row's
    task as `tasks.iloc[task_index].name`), task_index a column."""
    table = pa.table({"task": pa.array(tasks, pa.string()),
                      "task_index": pa.array(np.arange(len(tasks), dtype=np.int64))})
    pandas_meta = {
        "index_columns": ["task"],
        "column_indexes": [],
        "columns": [
            {"name": "task", "field_name": "task", "pandas_type": "unicode",
             "numpy_type": "object", "metadata": None},
            {"name": "task_index", "field_name": "task_index", "pandas_type": "int64",
             "numpy_type": "int64", "metadata": None},
        ],
        "creator": {"library": "pyarrow", "version": pa.__version__},
        "pandas_version": "2.2.0",
    }
    return table.replace_schema_metadata({b"pandas": json.dumps(pandas_meta).encode()})
