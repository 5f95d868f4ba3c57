"""Parquet storage of sweep and dataset tables: written in parts, resumed, merged in order.

A long run (`gearcore.studies.sweep.sweep`, `gearcore.studies.dataset.dataset`) writes each finished
chunk at once as a part file in ``<out>.parts/`` (`write_part`); a re-run reads what
is there (`existing_tables`), runs only the missing points, and at the end merges
everything into ``<out>`` in the run's order (`concat_tables`, `order_rows`,
`write_atomic`) and removes the parts (`remove_parts`).  Rows are identified by a
column of point ids.  pyarrow is an optional dependency (the ``sweep`` extra).
"""

import os
import uuid
from pathlib import Path

from ..model.params import Count, GearboxParams

__all__ = ["pyarrow_modules", "param_type", "read_table", "parts_dir", "existing_tables",
           "concat_tables", "write_atomic", "write_part", "remove_parts", "order_rows"]


def pyarrow_modules():
    """(pyarrow, pyarrow.parquet); a ValueError naming the extra to install when missing."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:  # pragma: no cover - depends on the installation
        raise ValueError("Sweep tables need pyarrow: pip install 'gearcore-lab[sweep]'.") from None
    return pa, pq


def param_type(name):
    """The Arrow type of parameter `name`'s column: int64 for counts, text for faults and A."""
    pa, _ = pyarrow_modules()
    if name in ("faults", "A"):
        return pa.string()
    return pa.int64() if isinstance(GearboxParams.param[name], Count) else pa.float64()


def read_table(path):
    """A sweep or dataset table written by `gearcore.studies.sweep.sweep` or
    `gearcore.studies.dataset.dataset` (a `pyarrow.Table`)."""
    _, pq = pyarrow_modules()
    return pq.read_table(path)


def parts_dir(out):
    """The folder of the part files of table `out`."""
    return Path(str(out) + ".parts")


def existing_tables(out):
    """Tables already written for `out`: the merged file and the parts of a run cut short."""
    _, pq = pyarrow_modules()
    tables = []
    out = Path(out)
    if out.exists():
        tables.append(pq.read_table(out))
    parts = parts_dir(out)
    if parts.is_dir():
        for f in sorted(parts.glob("part-*.parquet")):
            try:
                tables.append(pq.read_table(f))
            except Exception:  # a part cut off mid-write: its points are simply run again
                continue
    return tables


def concat_tables(tables):
    """The non-empty `tables` one after the other (schemas widened to fit), or None."""
    pa, _ = pyarrow_modules()
    tables = [t for t in tables if t.num_rows]
    if not tables:
        return None
    return pa.concat_tables(tables, promote_options="permissive")


def write_atomic(table, path):
    """Write `table` to `path` through a temporary file, so a reader never sees half a file."""
    _, pq = pyarrow_modules()
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex}.tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, path)


def write_part(table, out):
    """Write one finished chunk of table `out` as a new part file."""
    write_atomic(table, parts_dir(out) / f"part-{uuid.uuid4().hex}.parquet")


def remove_parts(out):
    """Delete the part files of `out` (once merged) and their folder if it is then empty."""
    parts = parts_dir(out)
    for f in parts.glob("part-*.parquet"):
        f.unlink()
    try:
        parts.rmdir()
    except OSError:
        pass


def order_rows(table, ids_in_order, id_column="point_id"):
    """Rows of `table` for `ids_in_order` (in that order, one each), then every other row.

    Returns the table and how many of its first rows are those of `ids_in_order`.
    """
    pa, _ = pyarrow_modules()
    ids = table.column(id_column).to_pylist()
    first = {}
    for i, pid in enumerate(ids):
        first.setdefault(pid, i)
    wanted = [first[pid] for pid in ids_in_order if pid in first]
    wanted_set = set(ids_in_order)
    rest = sorted(i for pid, i in first.items() if pid not in wanted_set)
    return table.take(pa.array(wanted + rest, type=pa.int64())), len(wanted)
