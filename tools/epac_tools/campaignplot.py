"""epac-campaign report | plot: what a campaign's Parquet file says.

report: the runs by status, the metrics' distribution (min, median, p90,
p99, max over the runs that ran) per group (the text axes such as the mode,
or every grid point of a small grid), the worst and the best runs with the
epac-sil command line that repeats each.

plot: heat maps for grids of two axes or more (every pair of axes, the
worst value over the others and the draws; refused and faulted cells
marked), a line per group over a single numeric axis, CDFs and histograms
for Monte Carlo draws with the groups (modes) side by side, and the worst
runs re-run (deterministic) and plotted with ``epac-log plot``.
"""

from __future__ import annotations

import contextlib
import io
import itertools
import json
import math
import pathlib
import sys
from typing import Any

import numpy as np

from .campaign_store import CampaignError, read_meta, rerun_row, worst_rows
from .cli import EXIT_OK

#: metric units by name ending (summary.json's naming)
_UNITS = (("_m_per_s", "m/s"), ("_m", "m"), ("_n", "N"), ("_s", "s"))


#: units of the run keywords a grid may vary (the --set names carry theirs in
#: epac-sil --help)
_AXIS_UNITS = {"rate": "Hz", "duration": "s", "master_rate": "Hz", "poles": "1/s"}


def _axis_label(name: str) -> str:
    return f"{name} [{_AXIS_UNITS[name]}]" if name in _AXIS_UNITS else name


def _tick(v: Any) -> str:
    return f"{v:.6g}" if isinstance(v, float) else str(v)


def unit_of(name: str) -> str:
    for suffix, unit in _UNITS:
        if name.endswith(suffix):
            return unit
    if name.startswith("alpha_hat"):
        return "-"
    return "count"


class Results:
    """A results file: its metadata and columns (plain Python / numpy)."""

    def __init__(self, path: str | pathlib.Path):
        import pyarrow.parquet as pq
        self.path = pathlib.Path(path)
        if not self.path.is_file():
            raise CampaignError(f"{self.path}: no such results file")
        self.meta = read_meta(self.path)
        self.table = pq.read_table(self.path)
        self.rows = self.table.to_pylist()
        self.grid = list(self.meta["grid"])
        self.random = list(self.meta["random"])
        self.metrics = list(self.meta["metrics"])
        self.worst_by = self.meta["worst_by"]

    def values(self, col: str) -> list:
        return [r[col] for r in self.rows]

    def axis_values(self, col: str) -> list:
        """The values of a grid axis in first-seen (file) order."""
        return list(dict.fromkeys(self.values(col)))

    def text_axes(self) -> list[str]:
        return [a for a in self.grid if self.rows and isinstance(self.rows[0][a], str)
                and a != "poles"]

    def groups(self) -> list[str]:
        """Group by every grid axis for a small grid, else by the text axes."""
        npoints = len({tuple(r[a] for a in self.grid) for r in self.rows})
        if self.grid and npoints <= 30:
            return list(self.grid)
        return self.text_axes()


def _stats(v: list) -> dict:
    x = np.array([np.nan if a is None else a for a in v], dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return {"n": 0}
    return {"n": int(x.size), "min": float(x.min()), "median": float(np.median(x)),
            "p90": float(np.percentile(x, 90)), "p99": float(np.percentile(x, 99)),
            "max": float(x.max()), "mean": float(x.mean())}


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def report(res: Results, worst: int = 5) -> dict:
    """The report's figures."""
    rows = res.rows
    statuses: dict[str, int] = {}
    for r in rows:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
    keys = res.groups()
    groups = []
    for key in dict.fromkeys(tuple(r[k] for k in keys) for r in rows):
        sel = [r for r in rows if tuple(r[k] for k in keys) == key]
        st: dict[str, int] = {}
        for r in sel:
            st[r["status"]] = st.get(r["status"], 0) + 1
        ran = [r for r in sel if r["status"] in ("ok", "fault")]
        groups.append({"key": dict(zip(keys, key)), "runs": len(sel), "status": st,
                       "metrics": {m: _stats([r[m] for r in ran]) for m in res.metrics}})
    w = worst_rows(res.table, res.worst_by, worst)
    ok = [r for r in rows if r["status"] == "ok" and r[res.worst_by] is not None]
    best = sorted(ok, key=lambda r: r[res.worst_by])[:worst]
    cols = ["run", *res.grid, *res.random, "status", res.worst_by, "reason", "argv"]
    return {
        "name": res.meta["name"], "file": res.meta["file"], "results": str(res.path),
        "total_runs": res.meta["total_runs"], "rows": len(rows), "status": statuses,
        "group_by": keys, "groups": groups,
        "worst_by": res.worst_by,
        "worst": [{c: r.get(c) for c in cols} for r in w],
        "best": [{c: r.get(c) for c in cols} for r in best],
    }


def print_report(rep: dict, out=None) -> None:
    out = out or sys.stdout
    p = lambda *a: print(*a, file=out)   # noqa: E731
    p(f"campaign {rep['name']} ({rep['file']}): {rep['rows']} of {rep['total_runs']} runs "
      f"in {rep['results']}")
    p("status: " + ", ".join(f"{k} {v}" for k, v in sorted(rep["status"].items())))
    if rep["rows"] < rep["total_runs"]:
        p(f"  ({rep['total_runs'] - rep['rows']} runs not run yet: rerun epac-campaign run)")
    label = lambda g: " ".join(f"{k}={_fmt(v)}" for k, v in g["key"].items()) or "all"  # noqa
    width = max([len(label(g)) for g in rep["groups"]] + [5])
    metrics = list(rep["groups"][0]["metrics"]) if rep["groups"] else []
    p("")
    if rep["groups"] and max(g["runs"] for g in rep["groups"]) == 1:
        # one run per group (a small grid): one line per run
        p(f"{'run':{width}s}  {'status':>12s}  " + "  ".join(f"{m:>{max(len(m), 10)}s}"
                                                          for m in metrics))
        p(f"{'':{width}s}  {'':>12s}  " + "  ".join(f"{'[' + unit_of(m) + ']':>{max(len(m), 10)}s}"
                                                     for m in metrics))
        for g in rep["groups"]:
            st = next(iter(g["status"]))
            p(f"{label(g):{width}s}  {st:>12s}  " + "  ".join(
                f"{_fmt(g['metrics'][m].get('max')):>{max(len(m), 10)}s}" for m in metrics))
        metrics = []
    else:
        p(f"{'group':{width}s}  runs  " + "  ".join(f"{s:>12s}" for s in
                                                     ("ok", "fault", "refused", "error")))
    for g in rep["groups"] if metrics else []:
        st = g["status"]
        err = sum(v for k, v in st.items() if k not in ("ok", "fault", "config-error"))
        p(f"{label(g):{width}s}  {g['runs']:4d}  " + "  ".join(
            f"{v:12d}" for v in (st.get("ok", 0), st.get("fault", 0),
                                 st.get("config-error", 0), err)))
    for m in metrics:
        p("")
        p(f"{m} [{unit_of(m)}] over the runs that ran (ok or fault)")
        p(f"{'group':{width}s}  {'n':>5s}  " + "  ".join(
            f"{s:>10s}" for s in ("min", "median", "p90", "p99", "max")))
        for g in rep["groups"]:
            s = g["metrics"][m]
            if s["n"] == 0:
                p(f"{label(g):{width}s}  {0:5d}")
                continue
            p(f"{label(g):{width}s}  {s['n']:5d}  " + "  ".join(
                f"{s[k]:10.4g}" for k in ("min", "median", "p90", "p99", "max")))
    for title, key in (("worst", "worst"), ("best (ok)", "best")):
        if not rep[key]:
            continue
        p("")
        p(f"{title} runs by {rep['worst_by']}:")
        for r in rep[key]:
            axes = " ".join(f"{k}={_fmt(v)}" for k, v in r.items()
                            if k not in ("run", "status", "reason", "argv", rep["worst_by"]))
            p(f"  run {r['run']}: {r['status']}, {rep['worst_by']} = "
              f"{_fmt(r[rep['worst_by']])}; {axes}")
            if r["status"] != "ok" and r["reason"]:
                p(f"    {r['reason']}")
            p(f"    {r['argv']}")


def report_main(args) -> int:
    res = Results(args.results)
    rep = report(res, args.worst)
    if args.json == "-":
        json.dump(rep, sys.stdout, indent=2, default=str)
        print()
        return EXIT_OK
    print_report(rep)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rep, f, indent=2, default=str)
    return EXIT_OK


# --------------------------------------------------------------------------
# figures

def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _save(plt, fig, path: pathlib.Path) -> pathlib.Path:
    """fig laid out, written to path (PNG) and closed; path."""
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def _groups(res: Results, keys) -> list[tuple]:
    """The distinct values of the text axes keys over the rows, in row order."""
    return list(dict.fromkeys(tuple(r[k] for k in keys) for r in res.rows))


def _group_runs(res: Results, keys, group: tuple, metric: str) -> tuple[np.ndarray, int, int]:
    """The runs of a group (its values of the text axes keys) that ran (ok or
    fault): the metric's finite values, how many ran, how many faulted."""
    sel = [r for r in res.rows if tuple(r[k] for k in keys) == group
           and r["status"] in ("ok", "fault")]
    return (_finite([r[metric] for r in sel]), len(sel),
            sum(1 for r in sel if r["status"] == "fault"))


def _finite(v) -> np.ndarray:
    x = np.array([np.nan if a is None else a for a in v], dtype=float)
    return x[np.isfinite(x)]


def _logscale(x: np.ndarray) -> bool:
    x = x[np.isfinite(x)]
    return x.size > 1 and x.min() > 0 and x.max() / x.min() > 30


def _group_label(keys, key) -> str:
    return ", ".join(f"{k}={_fmt(v)}" for k, v in zip(keys, key)) or "all"


def plot_montecarlo(res: Results, metric: str, out: pathlib.Path) -> list[pathlib.Path]:
    """CDF (groups overlaid) and histograms (groups side by side) of a metric."""
    plt = _plt()
    keys = res.text_axes()
    groups = _groups(res, keys)
    data = {g: _group_runs(res, keys, g, metric) for g in groups}
    allx = np.concatenate([d[0] for d in data.values()]) if data else np.array([])
    if allx.size == 0:
        return []
    log = _logscale(allx)
    unit = unit_of(metric)
    written = []

    fig, ax = plt.subplots(figsize=(7.5, 4.5), dpi=100)
    for g, (x, n, faults) in data.items():
        if x.size == 0:
            continue
        xs = np.sort(x)
        ax.step(xs, np.arange(1, xs.size + 1) / xs.size, where="post",
                label=f"{_group_label(keys, g)} (n={n}, {faults} faulted)")
    if log:
        ax.set_xscale("log")
    ax.set_xlabel(f"{metric} [{unit}]")
    ax.set_ylabel("fraction of runs ≤ x")
    ax.set_title(f"{res.meta['name']}: CDF of {metric}")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    written.append(_save(plt, fig, out / f"cdf_{metric}.png"))

    fig, axes = plt.subplots(1, len(groups), figsize=(3.2 * len(groups) + 1, 3.6), dpi=100,
                             sharex=True, sharey=True, squeeze=False)
    lo, hi = allx.min(), allx.max()
    if log:
        bins = np.logspace(math.log10(lo), math.log10(hi), 31)
    else:
        bins = np.linspace(lo, hi if hi > lo else lo + 1.0, 31)
    for ax, g in zip(axes[0], groups):
        x, n, faults = data[g]
        ax.hist(x, bins=bins, color="C0")
        ax.set_title(f"{_group_label(keys, g)}\n(n={n}, {faults} faulted)", fontsize=9)
        if log:
            ax.set_xscale("log")
        ax.set_xlabel(f"{metric} [{unit}]", fontsize=8)
        ax.grid(True, alpha=0.3)
    axes[0][0].set_ylabel("runs")
    fig.suptitle(f"{res.meta['name']}: {metric}", fontsize=10)
    written.append(_save(plt, fig, out / f"hist_{metric}.png"))
    return written


def plot_overview_montecarlo(res: Results, metrics: list[str], out: pathlib.Path):
    """One figure: the CDFs of up to three metrics, groups overlaid."""
    plt = _plt()
    keys = res.text_axes()
    groups = _groups(res, keys)
    metrics = metrics[:3]
    fig, axes = plt.subplots(1, len(metrics), figsize=(4.6 * len(metrics), 3.9), dpi=100,
                             squeeze=False)
    for ax, m in zip(axes[0], metrics):
        allx = _finite([r[m] for r in res.rows if r["status"] in ("ok", "fault")])
        for g in groups:
            x, _, faults = _group_runs(res, keys, g, m)
            x = np.sort(x)
            if x.size:
                ax.step(x, np.arange(1, x.size + 1) / x.size, where="post",
                        label=_group_label(keys, g) + (f" ({faults} faulted)" if faults else ""))
        if _logscale(allx):
            ax.set_xscale("log")
        ax.set_xlabel(f"{m} [{unit_of(m)}]")
        ax.grid(True, alpha=0.3)
    axes[0][0].set_ylabel("fraction of runs ≤ x")
    axes[0][0].legend(loc="lower right", fontsize=8)
    n = len(res.rows)
    draws = len({r["draw"] for r in res.rows})
    varied = ", ".join(res.random)
    fig.suptitle(f"{res.meta['name']}: {n} runs ({draws} draws"
                 f"{', each in ' + str(len(groups)) + ' settings of ' + '/'.join(keys) if keys else ''}); "
                 f"drawn: {varied}", fontsize=10)
    return [_save(plt, fig, out / "overview.png")]


_AGG = {"worst": np.max, "median": np.median, "best": np.min}


def _cells(res: Results, a: str, b: str, metric: str, agg: str = "worst"):
    """For every (a, b) cell: the metric over the runs that ran in it,
    aggregated (worst = the largest, median, best = the smallest), and the
    counts of refused (config-error), faulted and all rows."""
    av, bv = res.axis_values(a), res.axis_values(b)
    vals: dict = {}
    refused = np.zeros((len(bv), len(av)), dtype=int)
    faulted = np.zeros_like(refused)
    total = np.zeros_like(refused)
    ai = {v: k for k, v in enumerate(av)}
    bi = {v: k for k, v in enumerate(bv)}
    for r in res.rows:
        i, j = bi[r[b]], ai[r[a]]
        total[i, j] += 1
        if r["status"] == "config-error":
            refused[i, j] += 1
        elif r["status"] != "ok":
            faulted[i, j] += 1
        v = r[metric]
        if r["status"] in ("ok", "fault") and v is not None and math.isfinite(v):
            vals.setdefault((i, j), []).append(v)
    cell = np.full((len(bv), len(av)), np.nan)
    for (i, j), v in vals.items():
        cell[i, j] = _AGG[agg](np.array(v, dtype=float))
    return av, bv, cell, refused, faulted, total


def plot_heatmaps(res: Results, metric: str, out: pathlib.Path,
                  agg: str = "worst") -> list[pathlib.Path]:
    plt = _plt()
    from matplotlib import patheffects
    from matplotlib.colors import LogNorm, Normalize
    axes_ = [a for a in res.grid if len(res.axis_values(a)) > 1]
    written = []
    halo = [patheffects.withStroke(linewidth=2.5, foreground="white")]
    for a, b in itertools.combinations(axes_, 2):
        av, bv, worst, refused, faulted, total = _cells(res, a, b, metric, agg)
        others = [x for x in axes_ if x not in (a, b)] + (["draws"] if res.random else [])
        fig, ax = plt.subplots(figsize=(1.1 * len(av) + 3.2, 0.7 * len(bv) + 2.2), dpi=100)
        fin = worst[np.isfinite(worst)]
        norm = None
        if fin.size:
            norm = LogNorm(fin[fin > 0].min(), fin.max()) if _logscale(fin) and \
                (fin > 0).any() else Normalize(fin.min(), fin.max())
        im = ax.imshow(np.ma.masked_invalid(worst), origin="lower", aspect="auto",
                       cmap="viridis", norm=norm)
        ax.set_facecolor("#dddddd")
        for i in range(len(bv)):
            for j in range(len(av)):
                txt = []
                if refused[i, j]:
                    txt.append("refused" if refused[i, j] == total[i, j]
                               else f"{refused[i, j]}/{total[i, j]} refused")
                if faulted[i, j]:
                    txt.append(f"{faulted[i, j]}/{total[i, j]} not ok")
                if txt:
                    ax.text(j, i, "\n".join(txt), ha="center", va="center", fontsize=7,
                            color="red" if faulted[i, j] else "black", path_effects=halo)
        ax.set_xticks(range(len(av)), [_tick(v) for v in av], rotation=45 if len(av) > 6 else 0,
                      fontsize=8)
        ax.set_yticks(range(len(bv)), [_tick(v) for v in bv], fontsize=8)
        ax.set_xlabel(_axis_label(a))
        ax.set_ylabel(_axis_label(b))
        if fin.size:
            fig.colorbar(im, ax=ax, label=f"{metric} [{unit_of(metric)}]")
        how = f"{agg} over {', '.join(others)}" if others else "one run per cell"
        ax.set_title(f"{res.meta['name']}: {metric}\n({how}; grey: no run ran)", fontsize=9)
        name = f"heatmap_{metric}_{_safe(a)}_{_safe(b)}{'' if agg == 'worst' else '_' + agg}.png"
        written.append(_save(plt, fig, out / name))
    return written


def plot_lines(res: Results, metric: str, out: pathlib.Path) -> list[pathlib.Path]:
    """A metric over the one numeric grid axis, a line per group of the text axes."""
    plt = _plt()
    text = res.text_axes()
    num = [a for a in res.grid if a not in text and len(res.axis_values(a)) > 1]
    if len(num) != 1:
        return []
    x_ax = num[0]
    groups = _groups(res, text)
    fig, ax = plt.subplots(figsize=(7.5, 4.5), dpi=100)
    allx = np.array(res.axis_values(x_ax), dtype=float)
    for g in groups:
        xs, ys, bad = [], [], []
        for xv in res.axis_values(x_ax):
            sel = [r for r in res.rows if r[x_ax] == xv and tuple(r[k] for k in text) == g]
            v = _finite([r[metric] for r in sel if r["status"] in ("ok", "fault")])
            if any(r["status"] != "ok" for r in sel):
                bad.append(xv)
            if v.size:
                xs.append(xv)
                ys.append(np.median(v) if res.random else v.max())
        line, = ax.plot(xs, ys, "o-", label=_group_label(text, g))
        if bad:
            for xv in bad:
                ax.axvline(xv, color=line.get_color(), alpha=0.25, linestyle=":")
    if _logscale(allx):
        ax.set_xscale("log")
    ys_all = _finite([r[metric] for r in res.rows if r["status"] in ("ok", "fault")])
    if _logscale(ys_all):
        ax.set_yscale("log")
    ax.set_xlabel(_axis_label(x_ax))
    ax.set_ylabel(f"{metric} [{unit_of(metric)}]" + (" (median over draws)" if res.random
                                                      else ""))
    ax.set_title(f"{res.meta['name']}: {metric} over {x_ax} (dotted: a run not ok)")
    ax.grid(True, alpha=0.3, which="both")
    ax.legend(fontsize=8)
    return [_save(plt, fig, out / f"lines_{metric}_{_safe(x_ax)}.png")]


def _safe(name: str) -> str:
    return "".join(ch if ch.isalnum() else "_" for ch in name)


def plot_worst(res: Results, n: int, out: pathlib.Path, quiet: bool = False) -> list:
    """Re-run the n worst runs from their argv and plot each with epac-log plot."""
    from . import log as epac_log
    from . import sil
    written = []
    for row in worst_rows(res.table, res.worst_by, n):
        d = out / "worst" / f"run-{int(row['run']):06d}"
        r = rerun_row(row)
        sil.write_run_dir(r, d)
        figs = d / "figs"
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):   # epac-log plot prints the PNGs it wrote
            rc = epac_log.main(["plot", str(d), "-o", str(figs), "-q"])
        if rc != EXIT_OK:
            raise CampaignError(f"epac-log plot {d} failed (exit {rc})")
        written += [pathlib.Path(line) for line in buf.getvalue().split()]
        if not quiet:
            print(f"epac-campaign: worst run {row['run']} ({row['status']}, {res.worst_by} = "
                  f"{_fmt(row[res.worst_by])}) re-run into {d}, plotted in {figs}; "
                  f"repeat: {row['argv']}", file=sys.stderr)
    return written


def plot(res: Results, out: pathlib.Path, metrics: list[str] | None = None,
         worst: int | None = None, quiet: bool = False,
         agg: str = "worst") -> list[pathlib.Path]:
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    metrics = metrics or res.metrics
    for m in metrics:
        if m not in res.metrics:
            raise CampaignError(f"--metric {m}: not in {res.path} (it has "
                                f"{', '.join(res.metrics)})")
    written: list[pathlib.Path] = []
    if not res.rows:
        raise CampaignError(f"{res.path}: no rows")
    multi = [a for a in res.grid if len(res.axis_values(a)) > 1]
    for m in metrics:
        x = _finite([r[m] for r in res.rows if r["status"] in ("ok", "fault")])
        if x.size == 0 or x.min() == x.max():
            if not quiet:
                print(f"epac-campaign: {m} is {_fmt(float(x[0])) if x.size else 'missing'} "
                      "in every run that ran: not plotted", file=sys.stderr)
            continue
        if len(multi) >= 2:
            written += plot_heatmaps(res, m, out, agg)
        written += plot_lines(res, m, out)
        if res.random:
            written += plot_montecarlo(res, m, out)
    if res.random:
        varied = [m for m in metrics
                  if len(set(_finite([r[m] for r in res.rows]).tolist())) > 1]
        if varied:
            written += plot_overview_montecarlo(res, varied, out)
    n = worst if worst is not None else max(1, int(res.meta.get("keep_traces", 0)))
    written += plot_worst(res, n, out, quiet)
    return written


def plot_main(args) -> int:
    res = Results(args.results)
    if args.worst is not None and args.worst < 0:
        raise CampaignError("--worst must be >= 0")
    paths = plot(res, pathlib.Path(args.out), args.metric, args.worst, agg=args.agg)
    for p in paths:
        print(p)
    return EXIT_OK


__all__ = ["Results", "report", "print_report", "plot", "unit_of"]
