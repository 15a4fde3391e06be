"""epac-campaign's campaign files: the TOML format, its checks, the runs it names.

A campaign is a TOML file (tools/campaigns/*.toml are examples and the
built-in campaigns; see tools/README.md for the format): a base run, grid
axes and random axes, the metrics to keep. load() reads and checks one
(CampaignError names the file and the key) into a Campaign; Campaign.point()
and expand() turn it into runs (sil.run keywords and the row's axis values).

Run i is draw ``i // G`` at grid point ``i % G`` (G grid points, the first
axis slowest), so the first rows (--limit) hold every grid point of the
first draws. A draw's random values depend only on the campaign's seed,
the draw number and the axis name (a hash, not a stream), so the same file
gives the same rows in any order, on any machine, and the grid points of
one draw share their random plant (modes are compared on the same plants).

This module imports no other campaign module: the others (campaign_store,
campaign_execute, campaign_cli) import it.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import pathlib
import tomllib
from typing import Any, Callable, Iterable, Iterator

import numpy as np

from . import sil
from .cli import BadInput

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

#: the largest campaign load() accepts (runs)
MAX_RUNS = 10_000_000


class CampaignError(BadInput):
    """A campaign file or results file that cannot be used; names file and key."""


# --------------------------------------------------------------------------
# the campaign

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


def expand(c: Campaign, runs: Iterable[int]) -> list[tuple[int, dict, dict]]:
    """The runs of c by number -> [(run, sil.run keywords, the row's axis values)]."""
    items = []
    for i in runs:
        kwargs, row = c.point(i)
        items.append((i, kwargs, row))
    return items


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


# --------------------------------------------------------------------------
# the campaign file

_CAMPAIGN_KEYS = ("name", "description", "seed", "samples", "seed_per_draw", "metrics",
                  "keep_traces", "worst_by")
_TOP_KEYS = ("campaign", "base", "grid", "random")
_DEFAULT_METRICS = ["rms_err_m_per_s", "max_err_m_per_s"]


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
    text, doc = _read_toml(f, path)
    _keys(f, doc, _TOP_KEYS)
    camp = doc.get("campaign", {})
    if not isinstance(camp, dict):
        raise CampaignError(f"{f}: [campaign] must be a table")
    _keys(f"{f}: [campaign]", camp, _CAMPAIGN_KEYS)
    settings = _campaign_settings(f, camp, path)
    base, base_params = _base_run(f, doc, path)
    probe = _probe(f, base, base_params)
    start = probe["summary"]["params"]      # every --set name, its value at the start
    seen: set[str] = set()                  # the axes' names so far
    grid = _grid_axes(f, doc.get("grid", []), path, base, base_params, start, seen)
    rnd = _random_axes(f, doc.get("random", []), base, base_params, start, seen)
    if settings["samples"] > 1 and not rnd:
        raise CampaignError(f"{f}: campaign.samples = {settings['samples']} but no "
                            "[[random]] axis (the runs would repeat)")
    metrics, metric_kind, worst_by = _metrics(f, camp, probe, seen)
    digest = hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()
    c = Campaign(path=path, **settings, base=base, base_params=base_params, grid=grid,
                 random=rnd, metrics=metrics, metric_kind=metric_kind, worst_by=worst_by,
                 digest=digest, text=text)
    if c.total > MAX_RUNS:
        raise CampaignError(f"{f}: {c.total} runs: more than 10 000 000 (check the grid)")
    return c


def _read_toml(f: str, path: pathlib.Path) -> tuple[str, dict]:
    """The file's text and its TOML document."""
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise CampaignError(f"{f}: cannot read ({exc})") from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CampaignError(f"{f}: not valid TOML: {exc}") from None
    return text, doc


def _campaign_settings(f: str, camp: dict, path: pathlib.Path) -> dict:
    """[campaign]'s scalars -> Campaign's name, description, seed, samples,
    seed_per_draw and keep_traces (the metrics come later, from the probe)."""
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
    return {"name": name, "description": description, "seed": seed, "samples": samples,
            "seed_per_draw": seed_per_draw, "keep_traces": keep}


def _base_run(f: str, doc: dict, path: pathlib.Path) -> tuple[dict, dict]:
    """[base]: (run() keywords, [base.params]: --set names -> values)."""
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
    return base, base_params


def _probe(f: str, base: dict, base_params: dict) -> dict:
    """The base run for one period: checks [base], and its summary names every
    --set parameter (with its value at the start), metric and counter."""
    try:
        return sil.run(**{**base, "duration": 1.0 / float(base.get("rate", 1000.0))},
                       params=base_params, trace=False, wait=True)
    except sil.SilConfigError as exc:
        raise CampaignError(f"{f}: [base]: {exc}") from None
    except (TypeError, ValueError) as exc:
        raise CampaignError(f"{f}: [base]: {exc}") from None


def _check_name(where: str, n, start: dict) -> None:
    """An axis's name: a run key, poles, or a --set name (in the probe's params)."""
    if not isinstance(n, str) or not n:
        raise CampaignError(f"{where}.name: expected a parameter name, got {n!r}")
    if n not in RUN_KEYS and n != POLES and n not in start:
        raise CampaignError(f"{where}.name: unknown parameter {n!r} (a run key: "
                            f"{', '.join(RUN_KEYS)}, or poles, or a --set name: "
                            "epac-sil --help lists them)")


def _axis_tables(f: str, section: str, tables, keys: tuple[str, ...], start: dict,
                 seen: set[str], check: Callable[[str, str], None] | None = None
                 ) -> Iterator[tuple[int, str, dict, str]]:
    """The tables of [[section]], checked: each a table of the given keys, with
    a parameter's name (_check_name, then check(where, name) if given) that is
    not already an axis (it goes into seen). Yields (j, where, table, name)."""
    if not isinstance(tables, list):
        raise CampaignError(f"{f}: {section} must be an array of tables ([[{section}]])")
    for j, ax in enumerate(tables):
        where = f"{f}: {section}[{j}]"
        if not isinstance(ax, dict):
            raise CampaignError(f"{where}: expected a table")
        _keys(where, ax, keys)
        n = ax.get("name")
        _check_name(where, n, start)
        if check is not None:
            check(where, n)
        if n in seen:
            raise CampaignError(f"{where}.name: {n!r} is already an axis")
        seen.add(n)
        yield j, where, ax, n


def _check_drawable(where: str, n: str) -> None:
    """A random axis's name: a number (a numeric run key or a --set name)."""
    if n == POLES or (n in RUN_KEYS and n not in RUN_NUMERIC):
        raise CampaignError(f"{where}.name: {n!r} cannot be drawn (a number: "
                            f"{', '.join(RUN_NUMERIC)} or a --set name)")


def _grid_axes(f: str, grid_t, path: pathlib.Path, base: dict, base_params: dict,
               start: dict, seen: set[str]) -> list[GridAxis]:
    """The [[grid]] tables -> GridAxis each; their names go into seen."""
    grid: list[GridAxis] = []
    keys = ("name", "values", "start", "stop", "num", "scale")
    for j, where, ax, n in _axis_tables(f, "grid", grid_t, keys, start, seen):
        values = _grid_values(where, ax)
        if n == POLES:
            grid.append(_poles_axis(where, values, start, base_params))
            continue
        values = _typed_grid_values(f, j, n, values, path, base, base_params)
        if len(set(map(repr, values))) != len(values):
            raise CampaignError(f"{where}.values: a value appears twice")
        grid.append(GridAxis(n, values, [str(v) for v in values]))
    return grid


def _typed_grid_values(f: str, j: int, n: str, values: list, path: pathlib.Path,
                       base: dict, base_params: dict) -> list:
    """Grid axis j's values checked for its kind: texts (scenario, mode, bus;
    each one the SIL takes), true/false (paper) or numbers (floats; seed and
    substeps whole)."""
    where = f"{f}: grid[{j}]"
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
        return values
    if n == "paper":
        if kinds != {bool}:
            raise CampaignError(f"{where}.values: paper takes true/false")
        return values
    for k, v in enumerate(values):
        _num(f"{where}.values[{k}]", v, integer=n in ("seed", "substeps"))
    return [float(v) if n not in ("seed", "substeps") else int(v) for v in values]


def _random_axes(f: str, rnd_t, base: dict, base_params: dict, start: dict,
                 seen: set[str]) -> list[RandomAxis]:
    """The [[random]] tables -> RandomAxis each; their names go into seen."""
    rnd: list[RandomAxis] = []
    keys = ("name", "relative", "uniform", "normal")
    for _, where, ax, n in _axis_tables(f, "random", rnd_t, keys, start, seen,
                                        _check_drawable):
        given = [k for k in ("relative", "uniform", "normal") if k in ax]
        if len(given) != 1:
            raise CampaignError(f"{where}: give exactly one of relative = PERCENT, "
                                "uniform = [LOW, HIGH], normal = [MEAN, STD]")
        dist = given[0]
        if dist == "relative":
            rnd.append(_relative_axis(where, n, ax["relative"], base, base_params, start))
        else:
            rnd.append(_interval_axis(where, n, dist, ax[dist]))
    return rnd


def _relative_axis(where: str, n: str, pct, base: dict, base_params: dict,
                   start: dict) -> RandomAxis:
    """relative = PERCENT: ± PERCENT % around the base run's value of n."""
    pct = _num(f"{where}.relative", pct)
    if not 0 < pct < 100:
        raise CampaignError(f"{where}.relative: percent in (0, 100), got {pct!r}")
    basev = base_params.get(n, base.get(n) if n in RUN_KEYS else start.get(n))
    if n in RUN_KEYS and basev is None:
        basev = {"duration": 10.0, "rate": 1000.0}.get(n)
    if basev is None:
        raise CampaignError(f"{where}.relative: {n} has no base value to vary "
                            "(set it in [base])")
    basev = _num(f"{where}: base value of {n}", basev)
    return RandomAxis(n, "relative", float(pct), float(basev))


def _interval_axis(where: str, n: str, dist: str, pair) -> RandomAxis:
    """uniform = [LOW, HIGH] or normal = [MEAN, STD]."""
    if not (isinstance(pair, list) and len(pair) == 2):
        expected = "LOW, HIGH" if dist == "uniform" else "MEAN, STD"
        raise CampaignError(f"{where}.{dist}: expected [{expected}]")
    a = _num(f"{where}.{dist}[0]", pair[0])
    b = _num(f"{where}.{dist}[1]", pair[1])
    if dist == "uniform" and not b > a:
        raise CampaignError(f"{where}.uniform: HIGH must be > LOW, got {pair!r}")
    if dist == "normal" and not b > 0:
        raise CampaignError(f"{where}.normal: STD must be > 0, got {pair!r}")
    return RandomAxis(n, dist, float(a), float(b))


def _metrics(f: str, camp: dict, probe: dict, seen: set[str]) -> tuple[list[str], dict, str]:
    """campaign.metrics (summary.json's metrics and counters) and worst_by ->
    (the metrics, name -> "metrics" | "counters", worst_by)."""
    kinds = {k: "metrics" for k in probe["metrics"]}
    kinds.update({k: "counters" for k in probe["counters"]})
    metrics = camp.get("metrics", _DEFAULT_METRICS)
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
    return list(metrics), {m: kinds[m] for m in metrics}, worst_by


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
