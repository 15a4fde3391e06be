"""epac-campaign: sweeps and Monte Carlo runs of the SIL as one command, on Dask.

A campaign is a TOML file (tools/campaigns/*.toml are examples and the
built-in campaigns; see tools/README.md for the format): a base run, grid
axes and random axes, the metrics to keep. Every run is one row of a Parquet
file with its parameters, its status and its metrics. The runs go through
the in-process SIL binding (epac_tools.sil), on Dask distributed: a
LocalCluster of worker processes on this machine by default, or an existing
cluster (--scheduler tcp://HOST:PORT).

Run i is draw ``i // G`` at grid point ``i % G`` (G grid points, the first
axis slowest), so the first rows (--limit) hold every grid point of the
first draws. A draw's random values depend only on the campaign's seed,
the draw number and the axis name (a hash, not a stream), so the same file
gives the same rows in any order, on any machine, and the grid points of
one draw share their random plant (modes are compared on the same plants).

Resumable: finished rows are checkpointed next to the output as they come
(OUT.parquet.parts/); a rerun of the same command skips them; the end merges
everything into OUT, sorted by run. A killed campaign loses only the runs
in flight.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import math
import os
import pathlib
import shlex
import signal
import sys
import time
import tomllib
import uuid
from typing import Any, Iterable, Sequence

import numpy as np

from . import sil
from .cli import EXIT_BAD_INPUT, EXIT_OK, BadInput

#: The built-in campaigns (tools/campaigns/ next to this package).
CAMPAIGN_DIR = pathlib.Path(__file__).resolve().parent.parent / "campaigns"

#: run() arguments a campaign's [base] and axes may set (the rest are --set names).
RUN_KEYS = ("scenario", "duration", "rate", "mode", "seed", "substeps", "master_rate",
            "paper", "bus")
#: of which numbers (random axes may draw them)
RUN_NUMERIC = ("duration", "rate", "master_rate")
#: a grid axis of observer pole pairs, placed by epac_tools.design (l1, l2)
POLES = "poles"
#: the model names the observer's placement depends on
MODEL_NAMES = ("m", "sigma0", "sigma1", "sigma2", "fc", "fs", "vs", "kba")
#: row columns the runner writes besides the axes and metrics
STATUS_COLUMNS = ("run", "draw", "seed", "status", "exit_status", "reason",
                  "first_fault_t_s", "argv")
#: statuses of rows (sil's, plus the runner's own)
STATUSES = ("ok", "fault", "config-error", "io-error", "error", "crashed")
METADATA_KEY = b"epac.campaign"

EXIT_INTERRUPTED = 130

#: Dask settings of the LocalCluster's workers: no statistical profiler (a
#: sample every 10 ms costs CPU the runs would use; a campaign's tasks are
#: all the same function)
LOCAL_WORKER_CONFIG = {"distributed.worker.profile.enabled": False}


class CampaignError(BadInput):
    """A campaign file or results file that cannot be used; names file and key."""


# --------------------------------------------------------------------------
# the campaign file

@dataclasses.dataclass
class GridAxis:
    name: str               # run key, --set name, or "poles"
    values: list            # as given (numbers, strings, or pole pairs)
    labels: list[str]       # one label per value (the row's column for poles)
    lgains: list | None = None   # poles: (l1, l2) per value


@dataclasses.dataclass
class RandomAxis:
    name: str               # --set name or numeric run key
    dist: str               # "relative" | "uniform" | "normal"
    a: float                # relative: percent; uniform: low; normal: mean
    b: float                # relative: base value; uniform: high; normal: std


@dataclasses.dataclass
class Campaign:
    path: pathlib.Path
    name: str
    description: str
    seed: int
    samples: int
    seed_per_draw: bool
    base: dict              # run() keywords (without params)
    base_params: dict       # --set names -> values
    grid: list[GridAxis]
    random: list[RandomAxis]
    metrics: list[str]      # summary.json metrics/counters names kept
    metric_kind: dict       # name -> "metrics" | "counters"
    keep_traces: int
    worst_by: str
    digest: str             # hash of the campaign's content
    text: str               # the file's text

    @property
    def grid_points(self) -> int:
        n = 1
        for ax in self.grid:
            n *= len(ax.values)
        return n

    @property
    def draws(self) -> int:
        return self.samples if self.random else 1

    @property
    def total(self) -> int:
        return self.grid_points * self.draws

    def axis_columns(self) -> list[str]:
        cols = []
        for ax in self.grid:
            cols.append(ax.name)
            if ax.name == POLES:
                cols += ["poles.l1", "poles.l2"]
        cols += [ax.name for ax in self.random]
        return cols

    def columns(self) -> list[str]:
        return ["run", "draw", *self.axis_columns(), "seed", "status", "exit_status",
                "reason", "first_fault_t_s", *self.metrics, "argv"]

    def point(self, i: int) -> tuple[dict, dict]:
        """Run i: (sil.run keywords, the row's axis values)."""
        if not 0 <= i < self.total:
            raise IndexError(i)
        draw, g = divmod(i, self.grid_points)
        kwargs = dict(self.base)
        params = dict(self.base_params)
        row: dict[str, Any] = {}
        # grid point g, first axis slowest
        idx = []
        for ax in reversed(self.grid):
            g, k = divmod(g, len(ax.values))
            idx.append(k)
        for ax, k in zip(self.grid, reversed(idx)):
            if ax.name == POLES:
                l1, l2 = ax.lgains[k]
                params["l1"], params["l2"] = l1, l2
                row[POLES] = ax.labels[k]
                row["poles.l1"], row["poles.l2"] = l1, l2
            else:
                _assign(kwargs, params, ax.name, ax.values[k])
                row[ax.name] = ax.values[k]
        for ax in self.random:
            v = draw_value(self.seed, draw, ax)
            _assign(kwargs, params, ax.name, v)
            row[ax.name] = v
        if self.seed_per_draw:
            kwargs["seed"] = draw_seed(self.seed, draw)
        kwargs["params"] = params
        row["draw"] = draw
        row["seed"] = int(kwargs.get("seed", 1))
        return kwargs, row


def _assign(kwargs: dict, params: dict, name: str, value) -> None:
    if name in RUN_KEYS:
        kwargs[name] = value
    else:
        params[name] = value


def _unit(seed: int, draw: int, name: str, k: int) -> float:
    """A uniform number in (0, 1) from (seed, draw, axis, k): the first 53
    bits of a SHA-256, so every draw is its own, in any order, forever."""
    h = hashlib.sha256(f"epac-campaign:{seed}:{draw}:{name}:{k}".encode()).digest()
    return ((int.from_bytes(h[:8], "big") >> 11) + 0.5) / 2.0 ** 53


def draw_value(seed: int, draw: int, ax: RandomAxis) -> float:
    """The value of a random axis in a draw."""
    u = _unit(seed, draw, ax.name, 0)
    if ax.dist == "relative":
        return ax.b * (1.0 + (ax.a / 100.0) * (2.0 * u - 1.0))
    if ax.dist == "uniform":
        return ax.a + (ax.b - ax.a) * u
    # normal: Box-Muller on two independent uniforms
    u2 = _unit(seed, draw, ax.name, 1)
    return ax.a + ax.b * math.sqrt(-2.0 * math.log(u)) * math.cos(2.0 * math.pi * u2)


def draw_seed(seed: int, draw: int) -> int:
    """The sensor-noise seed of a draw (seed_per_draw)."""
    h = hashlib.sha256(f"epac-campaign:{seed}:{draw}:seed".encode()).digest()
    return int.from_bytes(h[:4], "big")


_CAMPAIGN_KEYS = ("name", "description", "seed", "samples", "seed_per_draw", "metrics",
                  "keep_traces", "worst_by")
_TOP_KEYS = ("campaign", "base", "grid", "random")


def resolve_file(name: str | os.PathLike) -> pathlib.Path:
    """A campaign file by path, or a built-in by name ("robustness")."""
    p = pathlib.Path(name)
    if p.is_file():
        return p
    builtin = CAMPAIGN_DIR / f"{name}.toml"
    if not p.suffix and builtin.is_file():
        return builtin
    known = ", ".join(sorted(q.stem for q in CAMPAIGN_DIR.glob("*.toml")))
    raise CampaignError(f"{p}: no such campaign file (built-in campaigns: {known})")


def _num(where: str, v, *, integer=False, positive=False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise CampaignError(f"{where}: expected a number, got {v!r}")
    if integer and not isinstance(v, int):
        raise CampaignError(f"{where}: expected a whole number, got {v!r}")
    if not math.isfinite(v):
        raise CampaignError(f"{where}: must be finite, got {v!r}")
    if positive and not v > 0:
        raise CampaignError(f"{where}: must be > 0, got {v!r}")
    return v


def _keys(where: str, table: dict, allowed: Iterable[str]) -> None:
    allowed = tuple(allowed)
    for k in table:
        if k not in allowed:
            raise CampaignError(f"{where}: unknown key {k!r} (expected one of "
                                f"{', '.join(allowed)})")


def load(path: str | os.PathLike) -> Campaign:
    """Read and check a campaign file; CampaignError names the file and key."""
    path = resolve_file(path)
    f = str(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise CampaignError(f"{f}: cannot read ({exc})") from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CampaignError(f"{f}: not valid TOML: {exc}") from None
    _keys(f, doc, _TOP_KEYS)
    camp = doc.get("campaign", {})
    if not isinstance(camp, dict):
        raise CampaignError(f"{f}: [campaign] must be a table")
    _keys(f"{f}: [campaign]", camp, _CAMPAIGN_KEYS)
    name = camp.get("name", path.stem)
    if not isinstance(name, str) or not name:
        raise CampaignError(f"{f}: campaign.name: expected a text, got {name!r}")
    description = camp.get("description", "")
    if not isinstance(description, str):
        raise CampaignError(f"{f}: campaign.description: expected a text")
    seed = int(_num(f"{f}: campaign.seed", camp.get("seed", 0), integer=True))
    samples = int(_num(f"{f}: campaign.samples", camp.get("samples", 1), integer=True,
                       positive=True))
    seed_per_draw = camp.get("seed_per_draw", False)
    if not isinstance(seed_per_draw, bool):
        raise CampaignError(f"{f}: campaign.seed_per_draw: expected true or false")
    keep = int(_num(f"{f}: campaign.keep_traces", camp.get("keep_traces", 0), integer=True))
    if keep < 0:
        raise CampaignError(f"{f}: campaign.keep_traces: must be >= 0, got {keep}")

    # [base]: run() keywords and [base.params]
    base_t = doc.get("base", {})
    if not isinstance(base_t, dict):
        raise CampaignError(f"{f}: [base] must be a table")
    _keys(f"{f}: [base]", base_t, (*RUN_KEYS, "params"))
    base = {k: v for k, v in base_t.items() if k != "params"}
    base.setdefault("bus", "none")
    base_params = dict(base_t.get("params", {}))
    if not isinstance(base_t.get("params", {}), dict):
        raise CampaignError(f"{f}: [base.params] must be a table of --set NAME = VALUE")
    base["scenario"] = _scenario_path(f, "base.scenario", base.get("scenario", "sine"), path)
    try:
        probe = sil.run(**{**base, "duration": 1.0 / float(base.get("rate", 1000.0))},
                        params=base_params, trace=False, wait=True)
    except sil.SilConfigError as exc:
        raise CampaignError(f"{f}: [base]: {exc}") from None
    except (TypeError, ValueError) as exc:
        raise CampaignError(f"{f}: [base]: {exc}") from None
    start = probe["summary"]["params"]      # every --set name, its value at the start

    def check_name(where: str, n) -> None:
        if not isinstance(n, str) or not n:
            raise CampaignError(f"{where}.name: expected a parameter name, got {n!r}")
        if n not in RUN_KEYS and n != POLES and n not in start:
            raise CampaignError(f"{where}.name: unknown parameter {n!r} (a run key: "
                                f"{', '.join(RUN_KEYS)}, or poles, or a --set name: "
                                "epac-sil --help lists them)")

    grid: list[GridAxis] = []
    seen: set[str] = set()
    grid_t = doc.get("grid", [])
    if not isinstance(grid_t, list):
        raise CampaignError(f"{f}: grid must be an array of tables ([[grid]])")
    for j, ax in enumerate(grid_t):
        where = f"{f}: grid[{j}]"
        if not isinstance(ax, dict):
            raise CampaignError(f"{where}: expected a table")
        _keys(where, ax, ("name", "values", "start", "stop", "num", "scale"))
        n = ax.get("name")
        check_name(where, n)
        if n in seen:
            raise CampaignError(f"{where}.name: {n!r} is already an axis")
        seen.add(n)
        values = _grid_values(where, ax)
        if n == POLES:
            grid.append(_poles_axis(where, values, start, base_params))
            continue
        kinds = {type(v) for v in values}
        if n in ("scenario", "mode", "bus"):
            if kinds != {str}:
                raise CampaignError(f"{where}.values: {n} takes texts, got {values!r}")
            if n == "scenario":
                values = [_scenario_path(f, f"grid[{j}].values", v, path) for v in values]
            for k, v in enumerate(values):   # a mode or scenario that does not exist
                try:
                    sil.check(**{**base, n: v, "duration": 1.0}, params=base_params)
                except sil.SilConfigError as exc:
                    if f"--{n}" in str(exc) or n == "bus":
                        raise CampaignError(f"{where}.values[{k}]: {exc}") from None
        elif n == "paper":
            if kinds != {bool}:
                raise CampaignError(f"{where}.values: paper takes true/false")
        else:
            for k, v in enumerate(values):
                _num(f"{where}.values[{k}]", v, integer=n in ("seed", "substeps"))
            values = [float(v) if n not in ("seed", "substeps") else int(v) for v in values]
        if len(set(map(repr, values))) != len(values):
            raise CampaignError(f"{where}.values: a value appears twice")
        grid.append(GridAxis(n, values, [str(v) for v in values]))

    rnd: list[RandomAxis] = []
    rnd_t = doc.get("random", [])
    if not isinstance(rnd_t, list):
        raise CampaignError(f"{f}: random must be an array of tables ([[random]])")
    for j, ax in enumerate(rnd_t):
        where = f"{f}: random[{j}]"
        if not isinstance(ax, dict):
            raise CampaignError(f"{where}: expected a table")
        _keys(where, ax, ("name", "relative", "uniform", "normal"))
        n = ax.get("name")
        check_name(where, n)
        if n == POLES or (n in RUN_KEYS and n not in RUN_NUMERIC):
            raise CampaignError(f"{where}.name: {n!r} cannot be drawn (a number: "
                                f"{', '.join(RUN_NUMERIC)} or a --set name)")
        if n in seen:
            raise CampaignError(f"{where}.name: {n!r} is already an axis")
        seen.add(n)
        given = [k for k in ("relative", "uniform", "normal") if k in ax]
        if len(given) != 1:
            raise CampaignError(f"{where}: give exactly one of relative = PERCENT, "
                                "uniform = [LOW, HIGH], normal = [MEAN, STD]")
        dist = given[0]
        if dist == "relative":
            pct = _num(f"{where}.relative", ax["relative"])
            if not 0 < pct < 100:
                raise CampaignError(f"{where}.relative: percent in (0, 100), got {pct!r}")
            basev = base_params.get(n, base.get(n) if n in RUN_KEYS else start.get(n))
            if n in RUN_KEYS and basev is None:
                basev = {"duration": 10.0, "rate": 1000.0}.get(n)
            if basev is None:
                raise CampaignError(f"{where}.relative: {n} has no base value to vary "
                                    "(set it in [base])")
            basev = _num(f"{where}: base value of {n}", basev)
            rnd.append(RandomAxis(n, dist, float(pct), float(basev)))
        else:
            pair = ax[dist]
            if not (isinstance(pair, list) and len(pair) == 2):
                raise CampaignError(f"{where}.{dist}: expected [{'LOW, HIGH' if dist == 'uniform' else 'MEAN, STD'}]")
            a = _num(f"{where}.{dist}[0]", pair[0])
            b = _num(f"{where}.{dist}[1]", pair[1])
            if dist == "uniform" and not b > a:
                raise CampaignError(f"{where}.uniform: HIGH must be > LOW, got {pair!r}")
            if dist == "normal" and not b > 0:
                raise CampaignError(f"{where}.normal: STD must be > 0, got {pair!r}")
            rnd.append(RandomAxis(n, dist, float(a), float(b)))
    if samples > 1 and not rnd:
        raise CampaignError(f"{f}: campaign.samples = {samples} but no [[random]] axis "
                            "(the runs would repeat)")

    # the metrics: summary.json's metrics and counters
    kinds = {k: "metrics" for k in probe["metrics"]}
    kinds.update({k: "counters" for k in probe["counters"]})
    metrics = camp.get("metrics", ["rms_err_m_per_s", "max_err_m_per_s"])
    if not isinstance(metrics, list) or not metrics:
        raise CampaignError(f"{f}: campaign.metrics: expected a list of names")
    for k, m in enumerate(metrics):
        if m not in kinds:
            raise CampaignError(f"{f}: campaign.metrics[{k}]: {m!r} is not in summary.json's "
                                f"metrics or counters ({', '.join(kinds)})")
        if m in seen or m in STATUS_COLUMNS:
            raise CampaignError(f"{f}: campaign.metrics[{k}]: {m!r} is also a column name")
    if len(set(metrics)) != len(metrics):
        raise CampaignError(f"{f}: campaign.metrics: a name appears twice")
    worst_by = camp.get("worst_by", metrics[0])
    if worst_by not in metrics:
        raise CampaignError(f"{f}: campaign.worst_by: {worst_by!r} is not one of "
                            "campaign.metrics")

    digest = hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()
    c = Campaign(path, name, description, seed, samples, seed_per_draw, base, base_params,
                 grid, rnd, list(metrics), {m: kinds[m] for m in metrics}, keep, worst_by,
                 digest, text)
    if c.total > 10_000_000:
        raise CampaignError(f"{f}: {c.total} runs: more than 10 000 000 (check the grid)")
    return c


def _scenario_path(f: str, where: str, spec, path: pathlib.Path) -> str:
    """file:PATH relative to the campaign file, made absolute (workers run elsewhere)."""
    if not isinstance(spec, str):
        raise CampaignError(f"{f}: {where}: expected a scenario text, got {spec!r}")
    if spec.startswith("file:") and not os.path.isabs(spec[5:]):
        return "file:" + str((path.parent / spec[5:]).resolve())
    return spec


def _grid_values(where: str, ax: dict) -> list:
    if "values" in ax:
        if any(k in ax for k in ("start", "stop", "num", "scale")):
            raise CampaignError(f"{where}: give values = [...] or start/stop/num, not both")
        values = ax["values"]
        if not isinstance(values, list) or not values:
            raise CampaignError(f"{where}.values: expected a non-empty list")
        return list(values)
    missing = [k for k in ("start", "stop", "num") if k not in ax]
    if missing:
        raise CampaignError(f"{where}: give values = [...] or start, stop, num "
                            f"(missing {', '.join(missing)})")
    a = _num(f"{where}.start", ax["start"])
    b = _num(f"{where}.stop", ax["stop"])
    n = int(_num(f"{where}.num", ax["num"], integer=True, positive=True))
    scale = ax.get("scale", "linear")
    if scale not in ("linear", "log"):
        raise CampaignError(f"{where}.scale: 'linear' or 'log', got {scale!r}")
    if scale == "log" and not (a > 0 and b > 0):
        raise CampaignError(f"{where}: a log scale needs start, stop > 0")
    if n == 1:
        return [float(a)]
    if scale == "log":
        la, lb = math.log10(a), math.log10(b)
        return [float("%.12g" % 10 ** (la + (lb - la) * k / (n - 1))) for k in range(n)]
    return [float("%.12g" % (a + (b - a) * k / (n - 1))) for k in range(n)]


def _poles_axis(where: str, values: list, start: dict, base_params: dict) -> GridAxis:
    """Observer pole pairs -> (l1, l2) by epac_tools.design.place (epac-gains --place),
    on the firmware's model of the base run."""
    from .design import place
    from .gains import parse_pole
    from .model import Params

    model = {n: float(base_params.get(n, start[n])) for n in MODEL_NAMES}
    p = Params().replace(**model)
    labels, gains = [], []
    for k, pair in enumerate(values):
        w = f"{where}.values[{k}]"
        if not (isinstance(pair, list) and len(pair) == 2):
            raise CampaignError(f"{w}: a pole pair [P1, P2] (1/s; numbers, or texts "
                                f"like \"-3+2j\" or \"zero\"), got {pair!r}")
        try:
            poles = [parse_pole(str(x), p) for x in pair]
            placed = place(p, poles)
        except (BadInput, ValueError, np.linalg.LinAlgError) as exc:
            raise CampaignError(f"{w}: {exc}") from None
        labels.append(",".join(str(x) for x in pair))
        gains.append((float(placed.l1), float(placed.l2)))
    if len(set(labels)) != len(labels):
        raise CampaignError(f"{where}.values: a pole pair appears twice")
    return GridAxis(POLES, values, labels, gains)


# --------------------------------------------------------------------------
# running one chunk of runs (on a worker)

def run_one(kwargs: dict, row: dict, metrics: Sequence[str], kinds: dict) -> dict:
    """One run -> its row. Every outcome is a row: a config error, an I/O
    error or an exception in the binding is a status, never a lost row."""
    out = dict(row)
    try:
        args = sil.argv(**kwargs)
        out["argv"] = shlex.join(["epac-sil", *args])
        r = sil.run(**kwargs, trace=False, wait=True)
        out["status"] = r["status"]
        out["exit_status"] = int(r["exit_status"])
        out["reason"] = r["reason"]
        out["first_fault_t_s"] = r["summary"]["outcome"]["first_fault_t_s"]
        for m in metrics:
            out[m] = r[kinds[m]][m]
    except sil.SilConfigError as exc:
        out.update(status="config-error", exit_status=sil.EXIT_CONFIG, reason=str(exc))
    except sil.SilError as exc:
        out.update(status="io-error", exit_status=sil.EXIT_IO, reason=str(exc))
    except Exception as exc:   # noqa: BLE001 - a campaign never loses a row
        out.update(status="error", exit_status=-1, reason=f"{type(exc).__name__}: {exc}")
    out.setdefault("argv", "")
    for m in metrics:
        out.setdefault(m, None)
    out.setdefault("first_fault_t_s", None)
    return out


def run_chunk(items: list, metrics: Sequence[str], kinds: dict) -> tuple[list, float, float]:
    """Runs [(index, kwargs, row), ...] -> (rows, wall seconds and CPU seconds
    of this thread spent in the runs)."""
    rows = []
    t0, c0 = time.perf_counter(), time.thread_time()
    for i, kwargs, row in items:
        r = run_one(kwargs, row, metrics, kinds)
        r["run"] = i
        rows.append(r)
    return rows, time.perf_counter() - t0, time.thread_time() - c0


# --------------------------------------------------------------------------
# results: Parquet parts and the merged file

def _schema(c: Campaign):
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


def read_meta(path: pathlib.Path) -> dict:
    import pyarrow.parquet as pq
    try:
        schema = pq.read_schema(path)
    except Exception as exc:   # noqa: BLE001 - pyarrow raises several kinds
        raise CampaignError(f"{path}: not a Parquet file ({exc})") from None
    raw = (schema.metadata or {}).get(METADATA_KEY)
    if raw is None:
        raise CampaignError(f"{path}: not an epac-campaign results file (no campaign metadata)")
    return json.loads(raw)


def _write_part(c: Campaign, out: pathlib.Path, rows: list) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq
    d = parts_dir(out)
    d.mkdir(parents=True, exist_ok=True)
    table = pa.Table.from_pylist(rows, schema=_schema(c))
    name = f"part-{min(r['run'] for r in rows):09d}-{uuid.uuid4().hex[:8]}.parquet"
    tmp = d / (name + ".tmp")
    pq.write_table(table, tmp)
    with open(tmp, "rb") as fh:
        os.fsync(fh.fileno())
    os.replace(tmp, d / name)


def _existing(c: Campaign, out: pathlib.Path):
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
            tables.append(pq.read_table(p).cast(_schema(c)))
        except Exception as exc:   # noqa: BLE001
            raise CampaignError(f"{p}: cannot read ({exc}); remove it to rerun its rows") \
                from None
    if not tables:
        return None
    t = pa.concat_tables(tables)
    return t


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


def _merge(c: Campaign, out: pathlib.Path) -> int:
    """Everything done -> OUT (atomically), parts removed; the row count."""
    import pyarrow.parquet as pq
    t = _existing(c, out)
    if t is None:
        return 0
    t = _dedupe_sorted(t).replace_schema_metadata(_schema(c).metadata)
    tmp = out.with_name(out.name + ".partial")
    pq.write_table(t, tmp)
    with open(tmp, "rb") as fh:
        os.fsync(fh.fileno())
    os.replace(tmp, out)
    d = parts_dir(out)
    if d.is_dir():
        for p in d.iterdir():
            p.unlink()
        d.rmdir()
    return t.num_rows


# --------------------------------------------------------------------------
# the runner

class _Progress:
    """tqdm on a terminal; otherwise a plain line now and then (log files)."""

    def __init__(self, total: int, done: int, quiet: bool):
        self.total, self.done, self.quiet = total, done, quiet
        self.bar = None
        self.t0 = time.monotonic()
        self.last = 0.0
        self.start_done = done
        if not quiet and sys.stderr.isatty():
            from tqdm import tqdm
            self.bar = tqdm(total=total, initial=done, unit="run", file=sys.stderr,
                            dynamic_ncols=True, smoothing=0.05)

    def start(self) -> None:
        """The runs start now (after the cluster's start-up)."""
        self.t0 = time.monotonic()
        if self.bar is not None:
            self.bar.reset(total=self.total)
            self.bar.update(self.done)

    def update(self, n: int, bad: int) -> None:
        self.done += n
        if self.bar is not None:
            self.bar.update(n)
            if bad:
                self.bar.set_postfix(not_ok=bad, refresh=False)
            return
        now = time.monotonic()
        if not self.quiet and (now - self.last > 30.0 or self.done == self.total):
            self.last = now
            rate = (self.done - self.start_done) / max(now - self.t0, 1e-9)
            eta = (self.total - self.done) / rate if rate > 0 else math.inf
            print(f"epac-campaign: {self.done}/{self.total} runs "
                  f"({100.0 * self.done / max(self.total, 1):.0f} %), {rate:.1f} runs/s, "
                  f"{bad} not ok, eta {eta:.0f} s", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


@dataclasses.dataclass
class RunStats:
    """What a campaign run did (printed at the end; the benchmark reads it)."""
    total: int = 0            # runs in the campaign
    planned: int = 0          # runs of this invocation (after --limit and resume)
    skipped: int = 0          # already done
    ran: int = 0              # rows produced now
    not_ok: int = 0           # of which status != ok
    wall_s: float = 0.0       # wall time of the runs (cluster start excluded)
    compute_s: float = 0.0    # time inside the runs, summed over workers
    compute_cpu_s: float = 0.0  # CPU time of the runs' threads, summed
    workers: int = 0          # worker processes (0 = this process)
    rows: int = 0             # rows in the output at the end


def _chunks(items: list, size: int) -> list[list]:
    return [items[k:k + size] for k in range(0, len(items), size)]


def _pause_hook(done_rows: int) -> None:
    """Tests: EPAC_CAMPAIGN_TEST_PAUSE=N stops here (forever, until killed)
    once N rows are checkpointed, to kill a campaign at a known point."""
    n = os.environ.get("EPAC_CAMPAIGN_TEST_PAUSE")
    if n and done_rows >= int(n):
        print(f"epac-campaign: test pause after {done_rows} rows", file=sys.stderr, flush=True)
        while True:
            time.sleep(3600)


def run_campaign(c: Campaign, out: pathlib.Path, *, workers: int | None = None,
                 scheduler: str | None = None, limit: int | None = None,
                 chunk: int | None = None, restart: bool = False, quiet: bool = False,
                 checkpoint_s: float = 10.0, client=None) -> RunStats:
    """Run what is not done yet of c (the first `limit` runs) into out.

    workers=0 runs in this process without Dask; otherwise a LocalCluster of
    `workers` processes (default: the CPU count) with one thread each, or
    the cluster at `scheduler`, or `client`."""
    out = pathlib.Path(out)
    stats = RunStats(total=c.total)
    if restart:
        for p in (out, out.with_name(out.name + ".partial")):
            if p.exists():
                p.unlink()
        d = parts_dir(out)
        if d.is_dir():
            for p in d.iterdir():
                p.unlink()
            d.rmdir()
    out.parent.mkdir(parents=True, exist_ok=True)
    d = parts_dir(out)
    if d.is_dir():
        for p in d.glob("*.tmp"):     # a part being written when the campaign was killed
            p.unlink()
    existing = _existing(c, out)
    done = set(existing.column("run").to_pylist()) if existing is not None else set()
    n = c.total if limit is None else min(limit, c.total)
    todo = [i for i in range(n) if i not in done]
    stats.planned, stats.skipped = len(todo), n - len(todo)
    if not todo:
        stats.rows = _merge(c, out)
        return stats
    items = []
    for i in todo:
        kwargs, row = c.point(i)
        items.append((i, kwargs, row))
    progress = _Progress(n, n - len(todo), quiet)
    pending: list = []
    last_flush = time.monotonic()

    def collect(rows: list, seconds: float, cpu_s: float = 0.0) -> None:
        nonlocal last_flush
        pending.extend(rows)
        stats.ran += len(rows)
        stats.compute_s += seconds
        stats.compute_cpu_s += cpu_s
        stats.not_ok += sum(1 for r in rows if r["status"] != "ok")
        progress.update(len(rows), stats.not_ok)
        if time.monotonic() - last_flush >= checkpoint_s:
            flush()

    def flush() -> None:
        nonlocal last_flush
        if pending:
            _write_part(c, out, pending)
            pending.clear()
            _pause_hook(stats.ran + stats.skipped)
        last_flush = time.monotonic()

    interrupted = False
    try:
        if workers == 0 and scheduler is None and client is None:
            stats.workers = 0
            size = chunk or 16
            t0 = time.perf_counter()
            for part in _chunks(items, size):
                collect(*run_chunk(part, c.metrics, c.metric_kind))
            stats.wall_s = time.perf_counter() - t0
        else:
            stats.workers, stats.wall_s = _run_dask(c, items, collect, workers, scheduler,
                                                   chunk, client, quiet, progress.start)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        progress.close()
        flush()
    if interrupted:
        raise KeyboardInterrupt
    stats.rows = _merge(c, out)
    return stats


def _run_dask(c: Campaign, items: list, collect, workers, scheduler, chunk, client,
              quiet, started) -> tuple[int, float]:
    import logging

    import dask
    from distributed import Client, LocalCluster, as_completed
    from distributed.client import FutureCancelledError
    from distributed.scheduler import KilledWorker

    cluster = None
    own_client = client is None
    if client is None:
        if scheduler is not None:
            try:
                client = Client(scheduler, timeout="20s")
            except (OSError, TimeoutError) as exc:
                raise CampaignError(f"--scheduler {scheduler}: cannot connect ({exc})") \
                    from None
        else:
            n = workers if workers else (os.cpu_count() or 1)
            # the workers' own log stays quiet: what goes wrong in a run comes
            # back as its row, a lost worker as "crashed" rows; their shutdown
            # races (a heartbeat to a scheduler already closed) are no news
            with dask.config.set(LOCAL_WORKER_CONFIG):   # the nannies pass it on
                cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                       dashboard_address=None, silence_logs=logging.CRITICAL)
            client = Client(cluster)
    try:
        info = client.scheduler_info()["workers"]
        if not info:
            client.wait_for_workers(1, timeout=60)
            info = client.scheduler_info()["workers"]
        nproc = len(info)
        threads = sum(w.get("nthreads", 1) for w in info.values())
        if threads > nproc and not quiet:
            print(f"epac-campaign: note: the cluster's {nproc} workers have {threads} "
                  "threads; a process runs one simulation at a time (the SIL's HAL port is "
                  "process-global), so the runs on each worker queue up: start workers "
                  "with --nthreads 1 (dask worker ... --nworkers N --nthreads 1)",
                  file=sys.stderr)
        size = chunk or max(1, min(64, math.ceil(len(items) / (8 * max(nproc, 1)))))
        started()
        t0 = time.perf_counter()
        futures = {}
        for part in _chunks(items, size):
            fut = client.submit(run_chunk, part, c.metrics, c.metric_kind, pure=False)
            futures[fut] = part
        ac = as_completed(futures)
        for fut in ac:
            part = futures.pop(fut)
            try:
                collect(*fut.result())
            except (KilledWorker, FutureCancelledError, OSError) as exc:
                if len(part) > 1:   # find the run that kills its worker: one by one
                    for one in _chunks(part, 1):
                        f1 = client.submit(run_chunk, one, c.metrics, c.metric_kind,
                                           pure=False)
                        futures[f1] = one
                        ac.add(f1)
                else:
                    i, kwargs, row = part[0]
                    r = dict(row)
                    r.update(run=i, status="crashed", exit_status=-1,
                             reason=f"the worker process died running it ({type(exc).__name__})",
                             first_fault_t_s=None, argv=shlex.join(["epac-sil",
                                                                    *sil.argv(**kwargs)]))
                    for m in c.metrics:
                        r[m] = None
                    collect([r], 0.0)
        return nproc, time.perf_counter() - t0
    finally:
        if own_client:
            client.close()
        if cluster is not None:
            cluster.close()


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


# --------------------------------------------------------------------------
# command line

HELP = """\
Campaigns: sweeps and Monte Carlo runs of the epac SIL, in-process, on Dask.

  epac-campaign run FILE -o OUT.parquet [--workers N] [--scheduler ADDR] [--limit N]
  epac-campaign report OUT.parquet [--json PATH]
  epac-campaign plot OUT.parquet -o DIR [--worst N]
  epac-campaign list

FILE is a campaign TOML file or the name of a built-in one (robustness,
gains, rate: tools/campaigns/). `run` writes one Parquet row per run: the
run's number, draw and axis values, seed, status (ok, fault, config-error,
io-error, error, crashed), exit_status (epac-sil's), reason, the metrics
kept (summary.json's names and units) and argv (the epac-sil command line of
the same run). Rerunning the same command resumes: finished rows are kept
(checkpointed in OUT.parquet.parts/ as they come), only the missing ones
run. The traces of the worst runs (campaign.keep_traces) go to OUT.traces/.

Exit status: 0 done (runs that faulted are rows, not errors); 2 bad input
(the message names the file and key); 130 interrupted (rerun to resume).
"""


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="epac-campaign", description=HELP,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run a campaign into a Parquet file",
                       description="Run (or resume) a campaign. Runs are deterministic: "
                       "the same file gives the same rows, in any worker order.")
    r.add_argument("file", help="campaign TOML file, or a built-in name (robustness, gains, rate)")
    r.add_argument("-o", "--out", required=True, help="results, Parquet (OUT.parquet)")
    r.add_argument("--workers", type=int, default=None,
                   help="LocalCluster worker processes (default: the CPU count; "
                   "0 = no Dask, in this process)")
    r.add_argument("--scheduler", default=None,
                   help="an existing Dask cluster, tcp://HOST:PORT (its workers need "
                   "epac_tools and the SIL library; --nthreads 1 each)")
    r.add_argument("--limit", type=int, default=None, help="run only the first N rows")
    r.add_argument("--chunk", type=int, default=None,
                   help="runs per Dask task (default: about 8 tasks per worker, at most 64)")
    r.add_argument("--checkpoint", type=float, default=10.0,
                   help="seconds between checkpoints of finished rows (default 10)")
    r.add_argument("--restart", action="store_true",
                   help="discard the rows OUT already holds and start over")
    r.add_argument("--no-traces", action="store_true",
                   help="do not keep the worst runs' traces (campaign.keep_traces)")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress bar or summary")
    rep = sub.add_parser("report", help="summarise a results file")
    rep.add_argument("results", help="OUT.parquet of epac-campaign run")
    rep.add_argument("--json", default=None, help="also write the figures as JSON (- = stdout)")
    rep.add_argument("--worst", type=int, default=5, help="list the N worst runs (default 5)")
    pl = sub.add_parser("plot", help="figures of a results file")
    pl.add_argument("results", help="OUT.parquet of epac-campaign run")
    pl.add_argument("-o", "--out", required=True, help="folder for the PNG figures")
    pl.add_argument("--worst", type=int, default=None,
                    help="re-run the N worst runs and plot them with epac-log plot "
                    "(default: campaign.keep_traces, at least 1)")
    pl.add_argument("--metric", action="append", default=None,
                    help="metric(s) to plot (default: all kept; repeatable)")
    pl.add_argument("--agg", choices=("worst", "median", "best"), default="worst",
                    help="heat maps: a cell's value over the other axes and draws "
                    "(default worst: the largest)")
    sub.add_parser("list", help="the built-in campaigns")
    return p


def _print_stats(c: Campaign, out: pathlib.Path, s: RunStats) -> None:
    n = s.skipped + s.planned
    print(f"epac-campaign: {c.name}: {s.rows} of {c.total} rows in {out}"
          f" ({s.skipped} already done, {s.ran} run now, {s.not_ok} of them not ok)")
    if s.ran:
        where = f"{s.workers} worker process{'es' if s.workers != 1 else ''}" \
            if s.workers else "this process"
        share = s.compute_s / (s.wall_s * max(s.workers, 1)) if s.wall_s > 0 else math.nan
        print(f"  {s.ran / s.wall_s:.1f} runs/s on {where}; time in the runs "
              f"{100.0 * share:.0f} % of the workers' wall time")
    if n < c.total:
        print(f"  --limit: {c.total - n} runs not run yet (rerun without --limit to finish)")


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.command == "list":
            for p in sorted(CAMPAIGN_DIR.glob("*.toml")):
                c = load(p)
                print(f"{c.name:12s} {c.total:7d} runs  {c.description}")
            return EXIT_OK
        if args.command == "run":
            if args.workers is not None and args.workers < 0:
                raise CampaignError("--workers must be >= 0")
            if args.limit is not None and args.limit < 0:
                raise CampaignError("--limit must be >= 0")
            if args.chunk is not None and args.chunk < 1:
                raise CampaignError("--chunk must be >= 1")
            if not args.checkpoint > 0:
                raise CampaignError("--checkpoint must be > 0 s")
            c = load(args.file)
            out = pathlib.Path(args.out)
            previous = signal.signal(signal.SIGTERM, _sigterm)
            try:
                s = run_campaign(c, out, workers=args.workers, scheduler=args.scheduler,
                                 limit=args.limit, chunk=args.chunk, restart=args.restart,
                                 quiet=args.quiet, checkpoint_s=args.checkpoint)
            except KeyboardInterrupt:
                print(f"epac-campaign: interrupted; the finished rows are saved in "
                      f"{parts_dir(out)}: rerun the same command to resume", file=sys.stderr)
                return EXIT_INTERRUPTED
            finally:
                signal.signal(signal.SIGTERM, previous)
            if not args.quiet:
                _print_stats(c, out, s)
            if not args.no_traces:
                keep_traces(c, out, quiet=args.quiet)
            return EXIT_OK
        from . import campaignplot
        if args.command == "report":
            return campaignplot.report_main(args)
        return campaignplot.plot_main(args)
    except (BadInput, sil.SilError, OSError) as exc:   # OSError names its file
        print(f"epac-campaign: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:
        return EXIT_OK


def _sigterm(signum, frame):   # SIGTERM: save what is done, as Ctrl-C does
    raise KeyboardInterrupt


if __name__ == "__main__":
    sys.exit(main())
