"""epac-campaign's results: the Parquet rows, their checkpoints, their metadata.

Every run is one row of a Parquet file with its parameters, its status and
its metrics; the file's schema metadata (METADATA_KEY) holds the campaign
(name, file, digest, axes, metrics, its TOML text). Finished rows are
checkpointed next to the output as they come (OUT.parquet.parts/, one
part file per checkpoint, written atomically); merge() puts everything
into OUT, sorted by run, and removes the parts. A killed campaign loses only
the runs in flight; done_runs() tells a rerun which rows it can skip.

The readers of a results file (read_meta, worst_rows, rerun_row,
keep_traces) are here too: campaignplot imports them from this module.
"""

from __future__ import annotations

import json
import math
import os
import pathlib
import shlex
import sys
import uuid

import numpy as np

from . import sil
from .campaign_spec import POLES, Campaign, CampaignError

METADATA_KEY = b"epac.campaign"

__all__ = ["METADATA_KEY", "CampaignError", "schema", "parts_dir", "traces_dir",
           "read_meta", "write_part", "existing_rows", "done_runs", "merge",
           "discard", "remove_stale_parts", "worst_rows", "rerun_row", "keep_traces"]


# --------------------------------------------------------------------------
# results: Parquet parts and the merged file

def schema(c: Campaign):
    """The Arrow schema of c's rows, with the campaign in its metadata."""
    import pyarrow as pa
    fields = [pa.field("run", pa.int64()), pa.field("draw", pa.int64())]
    for ax in c.grid:
        if ax.name == POLES:
            fields += [pa.field(POLES, pa.string()), pa.field("poles.l1", pa.float64()),
                       pa.field("poles.l2", pa.float64())]
        elif isinstance(ax.values[0], str):
            fields.append(pa.field(ax.name, pa.string()))
        elif isinstance(ax.values[0], bool):
            fields.append(pa.field(ax.name, pa.bool_()))
        elif isinstance(ax.values[0], int):
            fields.append(pa.field(ax.name, pa.int64()))
        else:
            fields.append(pa.field(ax.name, pa.float64()))
    fields += [pa.field(ax.name, pa.float64()) for ax in c.random]
    fields += [pa.field("seed", pa.int64()), pa.field("status", pa.string()),
               pa.field("exit_status", pa.int8()), pa.field("reason", pa.string()),
               pa.field("first_fault_t_s", pa.float64())]
    fields += [pa.field(m, pa.float64() if c.metric_kind[m] == "metrics" else pa.int64())
               for m in c.metrics]
    fields.append(pa.field("argv", pa.string()))
    meta = {
        "name": c.name, "file": str(c.path), "digest": c.digest, "total_runs": c.total,
        "grid": [ax.name for ax in c.grid], "random": [ax.name for ax in c.random],
        "metrics": c.metrics, "worst_by": c.worst_by, "keep_traces": c.keep_traces,
        "samples": c.samples, "toml": c.text,
    }
    return pa.schema(fields, metadata={METADATA_KEY: json.dumps(meta).encode()})


def parts_dir(out: pathlib.Path) -> pathlib.Path:
    return out.with_name(out.name + ".parts")


def traces_dir(out: pathlib.Path) -> pathlib.Path:
    return out.with_name(out.stem + ".traces")


def _partial(out: pathlib.Path) -> pathlib.Path:
    """The merged file being written (renamed to out when complete)."""
    return out.with_name(out.name + ".partial")


def read_meta(path: pathlib.Path) -> dict:
    import pyarrow.parquet as pq
    try:
        file_schema = pq.read_schema(path)
    except Exception as exc:   # noqa: BLE001 - pyarrow raises several kinds
        raise CampaignError(f"{path}: not a Parquet file ({exc})") from None
    raw = (file_schema.metadata or {}).get(METADATA_KEY)
    if raw is None:
        raise CampaignError(f"{path}: not an epac-campaign results file (no campaign metadata)")
    return json.loads(raw)


def write_part(c: Campaign, out: pathlib.Path, rows: list) -> None:
    """A checkpoint: rows -> a new part file in OUT.parts/ (atomically)."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    d = parts_dir(out)
    d.mkdir(parents=True, exist_ok=True)
    table = pa.Table.from_pylist(rows, schema=schema(c))
    name = f"part-{min(r['run'] for r in rows):09d}-{uuid.uuid4().hex[:8]}.parquet"
    tmp = d / (name + ".tmp")
    pq.write_table(table, tmp)
    with open(tmp, "rb") as fh:
        os.fsync(fh.fileno())
    os.replace(tmp, d / name)


def existing_rows(c: Campaign, out: pathlib.Path):
    """The rows already done (merged file and parts), checked to be this campaign's."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    tables = []
    files = [out] if out.exists() else []
    d = parts_dir(out)
    if d.is_dir():
        files += sorted(d.glob("part-*.parquet"))
    for p in files:
        meta = read_meta(p)
        if meta.get("digest") != c.digest:
            raise CampaignError(
                f"{p}: holds rows of another campaign ({meta.get('name')!r} from "
                f"{meta.get('file')}, or this file before it was changed); use another "
                "-o, or --restart to discard them")
        try:
            tables.append(pq.read_table(p).cast(schema(c)))
        except Exception as exc:   # noqa: BLE001
            raise CampaignError(f"{p}: cannot read ({exc}); remove it to rerun its rows") \
                from None
    if not tables:
        return None
    t = pa.concat_tables(tables)
    return t


def done_runs(c: Campaign, out: pathlib.Path) -> set[int]:
    """The run numbers already done (in the merged file or the parts)."""
    existing = existing_rows(c, out)
    return set(existing.column("run").to_pylist()) if existing is not None else set()


def _dedupe_sorted(table):
    """Rows sorted by run, each run once (the first copy: every copy of a run
    is the same row, the runs are deterministic)."""
    import pyarrow as pa
    runs = table.column("run").to_numpy()
    order = np.argsort(runs, kind="stable")
    runs_sorted = runs[order]
    keep = np.ones(len(order), dtype=bool)
    keep[1:] = runs_sorted[1:] != runs_sorted[:-1]
    return table.take(pa.array(order[keep]))


def _remove_parts(out: pathlib.Path) -> None:
    """OUT.parts/ and everything in it, if it is there."""
    d = parts_dir(out)
    if d.is_dir():
        for p in d.iterdir():
            p.unlink()
        d.rmdir()


def merge(c: Campaign, out: pathlib.Path) -> int:
    """Everything done -> OUT (atomically), parts removed; the row count."""
    import pyarrow.parquet as pq
    t = existing_rows(c, out)
    if t is None:
        return 0
    t = _dedupe_sorted(t).replace_schema_metadata(schema(c).metadata)
    tmp = _partial(out)
    pq.write_table(t, tmp)
    with open(tmp, "rb") as fh:
        os.fsync(fh.fileno())
    os.replace(tmp, out)
    _remove_parts(out)
    return t.num_rows


def discard(out: pathlib.Path) -> None:
    """--restart: OUT, a half-written merge and every checkpoint removed."""
    for p in (out, _partial(out)):
        if p.exists():
            p.unlink()
    _remove_parts(out)


def remove_stale_parts(out: pathlib.Path) -> None:
    """The parts being written when the campaign was killed (*.tmp) removed."""
    d = parts_dir(out)
    if d.is_dir():
        for p in d.glob("*.tmp"):
            p.unlink()


# --------------------------------------------------------------------------
# the kept traces of the worst runs

def worst_rows(table, worst_by: str, n: int) -> list[dict]:
    """The n worst rows that ran: a fault first, then the largest worst_by."""
    rows = [r for r in table.to_pylist() if r["status"] in ("ok", "fault")]

    def key(r):
        v = r.get(worst_by)
        v = -math.inf if v is None or (isinstance(v, float) and math.isnan(v)) else v
        return (r["status"] == "fault", v)

    rows.sort(key=key, reverse=True)
    return rows[:n]


def rerun_row(row: dict) -> dict:
    """A row's run again from its argv, with its trace (deterministic: the
    same run, bit for bit)."""
    args = shlex.split(row["argv"])[1:]
    return sil.run_argv(args, trace=True, wait=True)


def keep_traces(c: Campaign, out: pathlib.Path, n: int | None = None,
                quiet: bool = False) -> list[pathlib.Path]:
    """Re-run the n worst runs (default: campaign.keep_traces) and write each
    as epac-sil writes a run (trace.csv, summary.json) under OUT.traces/."""
    import pyarrow.parquet as pq
    n = c.keep_traces if n is None else n
    if n <= 0 or not out.exists():
        return []
    rows = worst_rows(pq.read_table(out), c.worst_by, n)
    dirs = []
    for row in rows:
        r = rerun_row(row)
        d = sil.write_run_dir(r, traces_dir(out) / f"run-{int(row['run']):06d}")
        dirs.append(d)
        if not quiet:
            print(f"epac-campaign: kept the trace of run {row['run']} ({row['status']}, "
                  f"{c.worst_by} = {row.get(c.worst_by)}) in {d}", file=sys.stderr)
    return dirs
