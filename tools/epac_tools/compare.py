"""epac-compare: every control mode side by side on the same runs.

For each row (a setup of the paper's drive: a trajectory, a sensor, a plant)
it runs ``build/bin/epac-sil`` once per mode -- none, adaptive, robust and pi
at the firmware's default k_i -- and once per point of a k_i grid (and
optionally a k grid) of the pi mode, and prints one table of the settled
tracking RMS of e = v - v_d [m/s] (summary.json's
``metrics.rms_err_m_per_s``: t >= 1 s, square waves without 0.2 s after
each edge): every mode, the best PI of the sweep with its k_i, robust / best
PI and the mode that wins the row.  The Monte Carlo row runs
``build/bin/epac-mc`` (seeded draws of the plant's m, sigma0, sigma1, sigma2,
fc, fs within +/-30 %; every mode and every grid point on the same plants
and the same sensor noise) and gives the median and the p95 over the draws.

Every figure printed is one a run measured.  A run that faults (epac-sil's
exit 3: a drive fault, a non-finite state, an end stop) is shown as the
fault, never as a number.  A sweep point is left out of best PI when its run
faults, when the firmware refuses it (exit 2: k_i beyond the discrete
loop's bound) or when its error grows (the RMS of e over the last third of
the metric window more than GROWTH_LIMIT times the first third's, from
trace.csv); in the Monte Carlo, when any draw faulted or diverged.

The rows are data (``default_rows``: name, what it is, epac-sil options);
``--row NAME OPTIONS`` adds one.  ``epac-compare --help`` has the options.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import csv
import dataclasses
import json
import math
import os
import re
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .cli import (EXIT_CHECK_FAILED, EXIT_OK, ArgumentParser, BadInput, ToolError,
                  json_safe, positive_float, run_main)
from .mc import nearest_rank
from .model import firmware_defaults, format_value

PROG = "epac-compare"
REPO = Path(__file__).resolve().parents[2]
DEFAULT_SIL = REPO / "build" / "bin" / "epac-sil"
DEFAULT_MC = REPO / "build" / "bin" / "epac-mc"

#: The modes of the table's columns, each at its defaults (pi: the
#: firmware's default k_i).
MODES = ("none", "adaptive", "robust", "pi")
#: The swept modes: (mode, key tag) -- the pi mode (best PI) and the robust
#: mode, whose scheduled integral takes the same parameter ki (best robust).
SWEEPS = (("pi", "sweep"), ("robust", "rsweep"))
#: The pi mode's k_i grid [1/s^2] of best PI (the firmware refuses
#: k_i dt^2 >= 4 - 2 k dt: 3.8e6 at k = 100 1/s, 1 kHz).
KI_GRID = (0.0, 1e4, 2e4, 4e4, 8e4, 1.6e5, 3.2e5, 6.4e5, 1.28e6, 2.56e6)
#: The velocity gain k [1/s] of every run (the paper's), and best PI's k grid.
K_PAPER = 100.0
#: A run whose error's RMS over the last third of the window exceeds this
#: many times the first third's is growing (unstable): no best PI.
GROWTH_LIMIT = 4.0
#: ... judged only over a window of at least this many seconds (shorter
#: windows see a transient or a fraction of the trajectory's period).
GROWTH_MIN_WINDOW_S = 2.5
#: The realistic sensor: an encoder of 1e-6 m, 1e-3 m/s noise.
SENSOR = ("sensor.noise=1e-3", "sensor.res=1e-6")
#: Monte Carlo: draws per epac-mc process (the draws are split for --jobs).
MC_CHUNK = 250
MC_SPREAD = 0.3
DRAWN = ("m", "sigma0", "sigma1", "sigma2", "fc", "fs")


@dataclasses.dataclass(frozen=True)
class Row:
    """One row of the table: a scenario and its ``--set NAME=VALUE`` words."""

    name: str
    text: str
    scenario: str
    sets: tuple[str, ...] = ()
    substeps: int | None = None     # the plant's substeps (None: the base's)

    def options(self) -> list[str]:
        """The row's epac-sil options (after the base ones)."""
        out = ["--scenario", self.scenario]
        for word in self.sets:
            out += ["--set", word]
        if self.substeps is not None:
            out += ["--substeps", str(self.substeps)]
        return out


def plant(**factors: float) -> tuple[str, ...]:
    """``plant.NAME=VALUE`` words: the nominal plant (the firmware's
    defaults) times ``factors``; the firmware's model keeps the nominal."""
    nominal = firmware_defaults()
    return tuple(f"plant.{name}={format_value(nominal[name] * f)}"
                 for name, f in factors.items())


def default_rows() -> list[Row]:
    """The issue's cases, in the table's order."""
    every = {name: 1.0 for name in DRAWN}
    return [
        Row("sine", "paper sine 10 sin(10 t) m/s, ideal sensor", "sine"),
        Row("square", "paper square +/-10 m/s, period 2 s, ideal sensor", "square"),
        Row("sine-enc", "sine, encoder 1e-6 m + 1e-3 m/s noise", "sine", SENSOR),
        Row("slow-enc", "0.5 sin(3 t) m/s, encoder", "sine:0.5:3", SENSOR),
        Row("mismatch-enc", "sine, encoder, plant m fc fs sigma1 +30 %, sigma0 -30 % "
            "(model nominal)", "sine",
            SENSOR + plant(m=1.3, fc=1.3, fs=1.3, sigma1=1.3, sigma0=0.7)),
        Row("act-lag", "sine, actuator lag 1 ms, ideal sensor", "sine", ("act.tau=1e-3",)),
        Row("light", "sin(5 t) m/s, plant's six parameters / 10 (model nominal)",
            "sine:1:5", plant(**{n: 0.1 for n in every})),
        Row("heavy", "sin(5 t) m/s, plant's six parameters x 3 (model nominal)",
            "sine:1:5", plant(**{n: 3.0 for n in every})),
        Row("kba", f"sin(5 t) m/s, plant kba 0.3 (model {firmware_defaults()['kba']:g})",
            "sine:1:5", ("plant.kba=0.3",)),
        Row("stribeck-enc", "sine, encoder, plant Stribeck exponent 1 (model 2)", "sine",
            SENSOR + ("plant.delta=1",)),
        Row("ripple-enc", "sine, encoder, plant ripple 5 N sin(2 pi x / 0.01 m)", "sine",
            SENSOR + ("plant.ripple=5", "plant.ripple_period=0.01")),
        Row("load-enc", "sine, encoder, plant constant load 20 N", "sine",
            SENSOR + ("plant.load=20",)),
    ]


# ---- one epac-sil run ------------------------------------------------------------

def error_growth(trace: Path, t_start: float, edge_window: float) -> float:
    """RMS of e = v - v_d over the last third of the metric window divided by
    the first third's (the window as summary.json's metrics: t >= t_start,
    edge_window s after each jump of v_d left out); NaN (not judged) for a
    window shorter than GROWTH_MIN_WINDOW_S or of fewer than 30 samples."""
    data = np.loadtxt(trace, delimiter=",", skiprows=1, usecols=(0, 1, 3), ndmin=2)
    t, vd, v = data[:, 0], data[:, 1], data[:, 2]
    since = np.full_like(t, np.inf)
    span = float(np.ptp(vd)) if len(vd) else 0.0
    if span > 0.0:
        edges = np.flatnonzero(np.abs(np.diff(vd)) > 0.25 * span) + 1
        if len(edges):
            k = np.searchsorted(t[edges], t, side="right") - 1
            since = np.where(k >= 0, t - t[edges][np.maximum(k, 0)], np.inf)
    window = (t >= t_start - 1e-9) & (since >= edge_window - 1e-9)
    e, tw = (v - vd)[window], t[window]
    third = len(e) // 3
    if third < 10 or tw[-1] - tw[0] < GROWTH_MIN_WINDOW_S:
        return math.nan
    first = float(np.sqrt(np.mean(e[:third] ** 2)))
    last = float(np.sqrt(np.mean(e[-third:] ** 2)))
    if first == 0.0:
        return 1.0 if last == 0.0 else math.inf
    return last / first


_AT_T = re.compile(r"at t = ([-+0-9.eE]+) s")


def run_sil(binary: Path, options: list[str], out: Path) -> dict[str, Any]:
    """One epac-sil run; its outcome as a dict (status ok | fault | refused).

    ok and fault carry the run's rms and max |e| [m/s], the k [1/s] and k_i
    [1/s^2] it ran with (summary.json's params: k_run, ki_run) and, for ok,
    the error growth; a fault its time (fault_t_s) when the reason gives it.
    epac-sil's exit 1 (a file failed) is a ToolError.
    """
    argv = [str(binary), *options, "--out", str(out)]
    proc = subprocess.run(argv, capture_output=True, text=True, check=False)
    res: dict[str, Any] = {"argv": [Path(binary).name, *options], "exit_status": proc.returncode}
    if proc.returncode == 2:
        msg = proc.stderr.strip().splitlines()
        res.update(status="refused", reason=msg[0] if msg else "refused (exit 2)")
        return res
    if proc.returncode not in (0, 3):
        raise ToolError(EXIT_CHECK_FAILED, f"epac-sil exited {proc.returncode}: "
                        f"{proc.stderr.strip()}\n  command: {shlex.join(argv)}")
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    outcome, metrics, params = summary["outcome"], summary["metrics"], summary["params"]
    res.update(status=outcome["status"], reason=outcome["reason"],
               rms_m_per_s=metrics["rms_err_m_per_s"], max_m_per_s=metrics["max_err_m_per_s"],
               k_run=params["k"], ki_run=params["ki"])
    if res["status"] == "ok":
        g = error_growth(out / "trace.csv", metrics["t_start_s"], metrics["edge_window_s"])
        res["growth"] = g
        res["growing"] = bool(g > GROWTH_LIMIT)
    else:
        t = outcome.get("first_fault_t_s")
        if t is None:
            m = _AT_T.search(res["reason"])
            t = float(m.group(1)) if m else None
        res["fault_t_s"] = t
    return res


def admissible(res: dict[str, Any]) -> bool:
    """A sweep point that counts for best PI: ran, no fault, error not growing."""
    return (res.get("status") == "ok" and not res.get("growing", False)
            and res.get("rms_m_per_s") is not None and math.isfinite(res["rms_m_per_s"]))


def best_of(points: list[dict[str, Any]], key: str) -> dict[str, Any] | None:
    """The admissible point with the smallest ``key`` (first on a tie)."""
    ok = [p for p in points if p.get("admissible")]
    return min(ok, key=lambda p: p[key]) if ok else None


# ---- the Monte Carlo (epac-mc) ---------------------------------------------------

def run_mc_chunk(binary: Path, options: list[str], first: int, count: int,
                 out: Path) -> list[dict[str, str]]:
    """epac-mc on draws [first, first + count); its CSV rows."""
    argv = [str(binary), *options, "--first", str(first), "--runs", str(count),
            "--csv", str(out)]
    proc = subprocess.run(argv, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        msg = (f"epac-mc exited {proc.returncode}: {proc.stderr.strip()}\n"
               f"  command: {shlex.join(argv)}")
        raise BadInput(msg) if proc.returncode == 2 else ToolError(EXIT_CHECK_FAILED, msg)
    with open(out, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def mc_stats(rows: list[dict[str, str]]) -> dict[str, Any]:
    """Median, p95 (nearest rank, epac-mc's) and max of the draws' RMS [m/s];
    a draw that faulted or diverged counts as +inf and is counted."""
    rows = sorted(rows, key=lambda r: int(r["index"]))
    rms, bad = [], 0
    for r in rows:
        failed = int(r["faults"]) > 0 or int(r["diverged"]) != 0
        x = float(r["rms_m_per_s"])
        failed = failed or not math.isfinite(x)
        bad += failed
        rms.append(math.inf if failed else x)
    s = np.sort(np.asarray(rms, dtype=float))
    return {"draws": len(rms), "faulted": bad, "median_m_per_s": nearest_rank(s, 50.0),
            "p95_m_per_s": nearest_rank(s, 95.0),
            "max_m_per_s": float(s[-1]) if len(s) else math.nan, "rms_m_per_s": rms}


# ---- the table ---------------------------------------------------------------

def fmt_num(x: float | None) -> str:
    """An RMS for the table: 3 significant digits, scientific."""
    if x is None or not math.isfinite(x):
        return "fault"
    return f"{x:.2e}"


def fmt_ki(ki: float) -> str:
    """A k_i for the table: 0, 1e+04, 1.6e+05."""
    return "0" if ki == 0 else f"{ki:.3g}"


def cell(res: dict[str, Any]) -> str:
    """A mode's cell: the RMS, '!' when the error grows, or the fault."""
    status = res.get("status")
    if status == "refused":
        return "refused"
    if status != "ok":
        t = res.get("fault_t_s")
        return "fault" if t is None else f"fault@{t:.3g}s"
    return fmt_num(res["rms_m_per_s"]) + ("!" if res.get("growing") else "")


def winner(values: dict[str, float | None]) -> str:
    """The column with the smallest finite value, or '-'."""
    ok = {k: v for k, v in values.items() if v is not None and math.isfinite(v)}
    return min(ok, key=ok.get) if ok else "-"


def ratio(a: float | None, b: float | None) -> float | None:
    """a / b when both are finite numbers and b > 0."""
    if a is None or b is None or not (math.isfinite(a) and math.isfinite(b)) or b <= 0:
        return None
    return a / b


def summarise_row(row: Row, modes: dict[str, dict], sweep: list[dict],
                  rsweep: list[dict]) -> dict[str, Any]:
    """The row's figures: its runs, best PI, best robust (the robust mode's
    integral gain swept the same way), their ratios, the winner."""
    for p in (*sweep, *rsweep):
        p["admissible"] = admissible(p)
    best = best_of(sweep, "rms_m_per_s")
    rbest = best_of(rsweep, "rms_m_per_s")
    value = {m: (r["rms_m_per_s"] if r.get("status") == "ok" else None)
             for m, r in modes.items()}
    value["best PI"] = best["rms_m_per_s"] if best else None
    value["best robust"] = rbest["rms_m_per_s"] if rbest else None

    def point(b: dict | None) -> dict | None:
        return None if b is None else {"k": b["k"], "ki": b["ki"], "rms_m_per_s": b["rms_m_per_s"]}
    return {"name": row.name, "text": row.text, "options": row.options(),
            "modes": modes, "sweep": sweep, "robust_sweep": rsweep,
            "best_pi": point(best), "best_robust": point(rbest),
            "excluded": sum(not p["admissible"] for p in sweep),
            "ratio_robust_best_pi": ratio(value.get("robust"), value["best PI"]),
            "ratio_best_robust_best_pi": ratio(value["best robust"], value["best PI"]),
            "winner": winner(value)}


def summarise_mc(stats: dict[str, dict], sweep: list[dict], rsweep: list[dict],
                 which: str) -> dict[str, Any]:
    """One Monte Carlo line (``which`` = median_m_per_s or p95_m_per_s)."""
    best = best_of(sweep, which)
    rbest = best_of(rsweep, which)
    value = {m: stats[m][which] for m in MODES if m in stats}
    value["best PI"] = best[which] if best else None
    value["best robust"] = rbest[which] if rbest else None
    return {"best_pi": None if best is None else
            {"k": best["k"], "ki": best["ki"], which: best[which]},
            "best_robust": None if rbest is None else
            {"k": rbest["k"], "ki": rbest["ki"], which: rbest[which]},
            "ratio_robust_best_pi": ratio(value.get("robust"), value["best PI"]),
            "ratio_best_robust_best_pi": ratio(value["best robust"], value["best PI"]),
            "winner": winner(value), "values": value}


COLUMNS = ("row", *MODES, "best PI", "best ki", "excl", "best rob", "rob ki",
           "rob/bestPI", "bestrob/bestPI", "winner")


def table_lines(doc: dict[str, Any]) -> list[list[str]]:
    """The table's cells, one list per line (COLUMNS)."""
    lines = []
    k_grid = doc["setup"]["k_grid"]
    n_sweep = len(doc["setup"]["ki_grid"]) * len(k_grid)

    def best_ki(best: dict | None) -> str:
        if best is None:
            return "-"
        text = fmt_ki(best["ki"])
        if best["ki"] == max(doc["setup"]["ki_grid"]):
            text += "^"
        if len(k_grid) > 1:
            text += f" k{best['k']:g}"
        return text

    def rat_text(x: float | None) -> str:
        return "-" if x is None else f"{x:.3g}"

    for r in doc["rows"]:
        lines.append([r["name"], *(cell(r["modes"][m]) for m in MODES),
                      fmt_num(r["best_pi"]["rms_m_per_s"]) if r["best_pi"] else "none ok",
                      best_ki(r["best_pi"]), f"{r['excluded']}/{n_sweep}",
                      fmt_num(r["best_robust"]["rms_m_per_s"]) if r["best_robust"] else "none ok",
                      best_ki(r["best_robust"]),
                      rat_text(r["ratio_robust_best_pi"]),
                      rat_text(r["ratio_best_robust_best_pi"]), r["winner"]])
    mc = doc.get("mc")
    if mc:
        excl = sum(not p["admissible"] for p in mc["sweep"])
        for which, label in (("median_m_per_s", "mc median"), ("p95_m_per_s", "mc p95")):
            s = mc[which.split("_")[0]]
            best = s["best_pi"]
            rbest = s["best_robust"]
            lines.append([label, *(fmt_num(mc["modes"][m][which]) for m in MODES),
                          fmt_num(best[which]) if best else "none ok", best_ki(best),
                          f"{excl}/{n_sweep}",
                          fmt_num(rbest[which]) if rbest else "none ok", best_ki(rbest),
                          rat_text(s["ratio_robust_best_pi"]),
                          rat_text(s["ratio_best_robust_best_pi"]), s["winner"]])
    return lines


def header_lines(doc: dict[str, Any]) -> list[str]:
    """What the table is and how it was made."""
    s = doc["setup"]
    ki_pi = sorted({r["modes"]["pi"].get("ki_run") for r in doc["rows"]
                    if r["modes"]["pi"].get("ki_run") is not None})
    out = [f"{PROG}: settled tracking RMS of e = v - v_d [m/s] over t >= 1 s (square: 0.2 s "
           "after each edge left out), every mode on the same runs",
           "runs: " + " ".join(s["base_options"]) + " + the row's options; modes "
           + ", ".join(MODES) + " at their defaults (pi: ki = "
           + (", ".join(f"{k:g}" for k in ki_pi) if ki_pi else "the firmware's default")
           + " 1/s^2)",
           "best PI: mode pi, the smallest RMS over ki in {"
           + ", ".join(fmt_ki(k) for k in s["ki_grid"]) + "} 1/s^2 x k in {"
           + ", ".join(f"{k:g}" for k in s["k_grid"]) + "} 1/s; excl = sweep runs left out "
           f"(faulted, refused, or error growing > {GROWTH_LIMIT:g}x, judged from "
           f"{GROWTH_MIN_WINDOW_S:g} s of window); ^ = the grid's largest ki",
           "best rob: mode robust with its integral gain ki (the PI's parameter) swept "
           "over the same grid, the same exclusions; rob/bestPI = robust at its defaults "
           "over best PI, bestrob/bestPI = tuned against tuned"]
    mc = doc.get("mc")
    if mc:
        out.append(f"mc: {mc['draws']} seeded draws of m sigma0 sigma1 sigma2 fc fs within "
                   f"+/-{100 * MC_SPREAD:.0f} % (epac-mc " + " ".join(mc["options"])
                   + "): median / p95 over the draws, a faulted or diverged draw = +inf; "
                   "pi at the firmware's default ki; best PI per line, over the ki with no "
                   "faulted draw")
    out.append("command: " + doc["command"])
    return out


def notes_lines(doc: dict[str, Any]) -> list[str]:
    """The rows' definitions and every fault or growing run of the columns."""
    out = ["rows:"]
    for r in doc["rows"]:
        out.append(f"  {r['name']}: {r['text']}: " + " ".join(r["options"]))
    notes = []
    for r in doc["rows"]:
        for m in MODES:
            x = r["modes"][m]
            if x.get("status") != "ok":
                notes.append(f"  {r['name']} / {m}: {x['status']}: {x['reason']}")
            elif x.get("growing"):
                notes.append(f"  {r['name']} / {m}: '!' the error grows {x['growth']:.3g}x "
                             "(last third of the window against the first)")
    mc = doc.get("mc")
    if mc:
        for m in MODES:
            if mc["modes"][m]["faulted"]:
                notes.append(f"  mc / {m}: {mc['modes'][m]['faulted']} of {mc['draws']} draws "
                             "faulted or diverged")
    if notes:
        out += ["faults and growing errors in the mode columns:", *notes]
    return out


def format_text(doc: dict[str, Any]) -> str:
    """The plain-text table with its header and notes."""
    lines = table_lines(doc)
    widths = [max(len(c), *(len(l[i]) for l in lines)) for i, c in enumerate(COLUMNS)]

    def join(cells: Sequence[str]) -> str:
        return "  ".join(c.ljust(w) if i == 0 else c.rjust(w)
                         for i, (c, w) in enumerate(zip(cells, widths))).rstrip()

    body = [join(COLUMNS), join(["-" * w for w in widths]), *(join(l) for l in lines)]
    return "\n".join([*header_lines(doc), "", *body, "", *notes_lines(doc)]) + "\n"


def format_markdown(doc: dict[str, Any]) -> str:
    """The same as a Markdown table (header and notes as text around it)."""
    head = [f"{line}  " for line in header_lines(doc)]
    rows = ["| " + " | ".join(COLUMNS) + " |",
            "|" + "|".join(["---"] + ["---:"] * (len(COLUMNS) - 1)) + "|"]
    rows += ["| " + " | ".join(c.replace("|", "\\|") for c in l) + " |"
             for l in table_lines(doc)]
    notes = notes_lines(doc)
    notes = [notes[0]] + [f"- {n.strip()}" if n.startswith("  ") else f"\n{n}"
                          for n in notes[1:]]
    return "\n".join([*head, "", *rows, "", "\n".join(notes)]) + "\n"


# ---- the command ---------------------------------------------------------------

def float_list(text: str) -> list[float]:
    """argparse type: comma-separated finite numbers >= 0."""
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a list of numbers: {text!r}") from None
    if not values or not all(math.isfinite(v) and v >= 0 for v in values):
        raise argparse.ArgumentTypeError(f"need finite numbers >= 0, got {text!r}")
    return list(dict.fromkeys(values))


def build_parser() -> argparse.ArgumentParser:
    """The options of epac-compare."""
    p = ArgumentParser(
        prog=PROG, formatter_class=argparse.RawDescriptionHelpFormatter,
        description=(
            "Every control mode side by side on the same runs: one table of the settled\n"
            "tracking RMS of e = v - v_d [m/s] (t >= 1 s) per row (a trajectory, sensor and\n"
            "plant; all with epac-sil --paper at 1 kHz, k = 100 1/s): none, adaptive, robust,\n"
            "pi (the firmware's default ki), best PI (the pi mode's smallest RMS over a ki\n"
            "grid, faulted, refused and growing runs left out) with its ki, robust / best PI\n"
            "and the row's winner; and a Monte Carlo of seeded plant draws (epac-mc): median\n"
            "and p95 over the draws.  A faulted run is shown as the fault."),
        epilog=(
            "rows: " + ", ".join(r for r in ROW_NAMES) + ", mc (the Monte Carlo)\n"
            "units: --duration [s], --ki [1/s^2], --k [1/s]; RMS in m/s.\n"
            "--json FILE: every figure (each run's status, rms, max, k, ki, growth, argv;\n"
            "the Monte Carlo's per-draw RMS), non-finite values as null.\n"
            "examples:\n"
            "  epac-compare                       # every row, N = 1000 Monte Carlo\n"
            "  epac-compare --quick --markdown    # 50 draws, a Markdown table\n"
            "  epac-compare --rows sine,sine-enc --ki 0,1e4,1.6e5 --mc 0\n"
            "  epac-compare --row trip '--scenario sine --set plant.travel=0.01'\n"
            "exit status: 0 done (faulted runs are cells), 1 a binary failed, 2 bad input"))
    p.add_argument("--rows", default=None, metavar="A,B,...",
                   help="the rows to run, by name (default: all, with mc)")
    p.add_argument("--row", nargs=2, action="append", default=[], metavar=("NAME", "OPTIONS"),
                   help="one more row: NAME and its epac-sil options as one string "
                        "(--scenario S --set N=V ... [--substeps N], the plant's substeps for "
                        "stiff bristles), run whatever --rows says; repeatable")
    p.add_argument("--duration", type=positive_float, default=10.0,
                   help="simulated seconds per run, > 1 (default 10)")
    p.add_argument("--seed", type=int, default=1,
                   help="seed of the sensor noise and of the Monte Carlo draws (default 1)")
    p.add_argument("--ki", type=float_list, default=list(KI_GRID), metavar="LIST",
                   help="best PI's ki grid [1/s^2], comma-separated (default "
                        + ",".join(f"{k:g}" for k in KI_GRID) + ")")
    p.add_argument("--k", type=float_list, default=[K_PAPER], metavar="LIST",
                   help="best PI's k grid [1/s], comma-separated (default 100; the other "
                        "modes keep k = 100)")
    p.add_argument("--mc", type=int, default=None, metavar="N",
                   help="Monte Carlo draws, 0 = no Monte Carlo (default 1000; --quick 50)")
    p.add_argument("--quick", action="store_true", help="a small run: 50 Monte Carlo draws")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                   help="parallel runs (default: the CPU count)")
    p.add_argument("--json", type=Path, default=None, metavar="FILE",
                   help="write every figure as JSON to FILE")
    p.add_argument("--markdown", action="store_true", help="print a Markdown table")
    p.add_argument("--out", type=Path, default=None, metavar="DIR",
                   help="keep every epac-sil run's folder in DIR (default: a temporary "
                        "folder, removed)")
    p.add_argument("--epac-sil", type=Path, default=DEFAULT_SIL, help="the epac-sil binary")
    p.add_argument("--epac-mc", type=Path, default=DEFAULT_MC, help="the epac-mc binary")
    return p


ROW_NAMES = ("sine", "square", "sine-enc", "slow-enc", "mismatch-enc", "act-lag", "light",
             "heavy", "kba", "stribeck-enc", "ripple-enc", "load-enc")


def select_rows(args: argparse.Namespace) -> tuple[list[Row], bool]:
    """The rows to run and whether the Monte Carlo runs."""
    rows = default_rows()
    assert tuple(r.name for r in rows) == ROW_NAMES
    for name, text in args.row:
        words = shlex.split(text)
        if not re.fullmatch(r"[\w.-]+", name) or name in ROW_NAMES or name == "mc":
            raise BadInput(f"--row: {name!r} is not a new row name (letters, digits, . _ -)")
        scenario, sets, substeps, i = "sine", [], None, 0
        while i < len(words):
            if words[i] == "--scenario" and i + 1 < len(words):
                scenario = words[i + 1]
            elif words[i] == "--set" and i + 1 < len(words):
                sets.append(words[i + 1])
            elif words[i] == "--substeps" and i + 1 < len(words) and \
                    re.fullmatch(r"[1-9][0-9]{0,5}", words[i + 1]):
                substeps = int(words[i + 1])
            else:
                raise BadInput(f"--row {name}: only --scenario S, --set N=V and --substeps N "
                               f"(a whole number >= 1), got {' '.join(words[i:i + 2])!r}")
            i += 2
        rows.append(Row(name, "given with --row", scenario, tuple(sets), substeps))
    if args.rows is None:
        return rows, True
    wanted = [w.strip() for w in args.rows.split(",") if w.strip()]
    known = {r.name for r in rows} | {"mc"}
    unknown = [w for w in wanted if w not in known]
    if unknown or not wanted:
        raise BadInput(f"--rows: unknown {', '.join(unknown) or '(empty)'}; the rows are "
                       + ", ".join(sorted(known)))
    extra = {name for name, _ in args.row}
    return [r for r in rows if r.name in wanted or r.name in extra], "mc" in wanted


def grid_key(k: float, ki: float) -> str:
    """A sweep point's name in file names and the Monte Carlo's configs."""
    return f"k{format_value(k)}-ki{format_value(ki)}"


def run_all(args: argparse.Namespace, rows: list[Row], grid: list[tuple[float, float]],
            base: list[str], mc_base: list[str], n_mc: int) -> dict[tuple, Any]:
    """Every run, on --jobs threads each waiting for its process: key ->
    result.  Keys: (row, mode), (row, "sweep", k, ki), ("mc", config, first)
    with config "modes" (every column's mode) or a sweep point's grid_key."""
    mc_configs: dict[str, list[str]] = {}
    if n_mc > 0:
        mc_configs["modes"] = [arg for m in MODES for arg in ("--mode", m)]
        for sweep_mode, tag in SWEEPS:
            for k, ki in grid:
                mc_configs[f"{tag}-{grid_key(k, ki)}"] = [
                    "--mode", sweep_mode, "--set", f"k={format_value(k)}",
                    "--set", f"ki={format_value(ki)}"]
    with tempfile.TemporaryDirectory(prefix="epac-compare-") as tmp:
        work = args.out if args.out is not None else Path(tmp)
        try:
            work.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise BadInput(f"--out {work}: {exc.strerror}") from None
        with concurrent.futures.ThreadPoolExecutor(max_workers=args.jobs) as pool:
            futures: dict[tuple, concurrent.futures.Future] = {}
            for r in rows:
                for m in MODES:
                    futures[(r.name, m)] = pool.submit(
                        run_sil, args.epac_sil, [*base, "--mode", m, *r.options()],
                        work / f"{r.name}-{m}")
                for sweep_mode, tag in SWEEPS:
                    for k, ki in grid:
                        futures[(r.name, tag, k, ki)] = pool.submit(
                            run_sil, args.epac_sil,
                            [*base, "--mode", sweep_mode, *r.options(),
                             "--set", f"k={format_value(k)}", "--set", f"ki={format_value(ki)}"],
                            work / f"{r.name}-{sweep_mode}-{grid_key(k, ki)}")
            for name, opts in mc_configs.items():
                for first in range(0, n_mc, MC_CHUNK):
                    futures[("mc", name, first)] = pool.submit(
                        run_mc_chunk, args.epac_mc, [*mc_base, *opts], first,
                        min(MC_CHUNK, n_mc - first), Path(tmp) / f"mc-{name}-{first}.csv")
            try:
                return {key: f.result() for key, f in futures.items()}
            except BaseException:
                for f in futures.values():
                    f.cancel()
                raise


def _body(args: argparse.Namespace) -> int:
    start = time.monotonic()
    rows, with_mc = select_rows(args)
    n_mc = args.mc if args.mc is not None else (50 if args.quick else 1000)
    if not 0 <= n_mc <= 1_000_000:
        raise BadInput(f"--mc must lie in [0, 1000000], got {n_mc}")
    n_mc = n_mc if with_mc else 0
    if args.jobs < 1:
        raise BadInput(f"--jobs must be >= 1, got {args.jobs}")
    if args.seed < 0:
        raise BadInput(f"--seed must be >= 0, got {args.seed}")
    if not args.duration > 1.0:
        raise BadInput(f"--duration must exceed 1 s (the RMS is over t >= 1 s), "
                       f"got {args.duration:g}")
    for binary, needed in ((args.epac_sil, bool(rows)), (args.epac_mc, n_mc > 0)):
        if needed and not os.access(binary, os.X_OK):
            raise BadInput(f"{binary}: missing or not executable (run `make` first)")
    if not rows and n_mc == 0:
        raise BadInput("nothing to run (--rows mc with --mc 0?)")
    grid = [(k, ki) for k in args.k for ki in args.ki]
    dur = format_value(args.duration)
    base = ["--paper", "--rate", "1000", "--duration", dur, "--bus", "none",
            "--seed", str(args.seed), "--set", f"k={format_value(K_PAPER)}"]
    mc_base = ["--scenario", "sine", "--spread", format_value(MC_SPREAD), "--res", "1e-6",
               "--noise", "1e-3", "--rate", "1000", "--duration", dur,
               "--seed", str(args.seed), "--set", f"k={format_value(K_PAPER)}"]
    done = run_all(args, rows, grid, base, mc_base, n_mc)

    doc: dict[str, Any] = {
        "tool": PROG, "command": shlex.join([PROG, *args.argv]),
        "setup": {"base_options": ["epac-sil", *base], "duration_s": args.duration,
                  "rate_hz": 1000.0, "k": K_PAPER, "ki_grid": args.ki, "k_grid": args.k,
                  "growth_limit": GROWTH_LIMIT, "growth_min_window_s": GROWTH_MIN_WINDOW_S,
                  "seed": args.seed},
        "rows": []}
    for r in rows:
        modes = {m: done[(r.name, m)] for m in MODES}
        if all(x["status"] == "refused" for x in modes.values()):
            raise BadInput(f"row {r.name}: epac-sil refused it: {modes['none']['reason']}")
        sweep = [dict(done[(r.name, "sweep", k, ki)], k=k, ki=ki) for k, ki in grid]
        rsweep = [dict(done[(r.name, "rsweep", k, ki)], k=k, ki=ki) for k, ki in grid]
        doc["rows"].append(summarise_row(r, modes, sweep, rsweep))
    if n_mc > 0:
        per_cfg: dict[str, list] = {}
        for key, value in done.items():
            if key[0] == "mc":
                per_cfg.setdefault(key[1], []).extend(value)
        stats = {m: mc_stats([x for x in per_cfg["modes"] if x["mode"] == m]) for m in MODES}
        sweeps: dict[str, list] = {}
        for _, tag in SWEEPS:
            sweeps[tag] = []
            for k, ki in grid:
                st = mc_stats(per_cfg[f"{tag}-{grid_key(k, ki)}"])
                sweeps[tag].append(dict(st, k=k, ki=ki, admissible=st["faulted"] == 0))
        sweep, rsweep = sweeps["sweep"], sweeps["rsweep"]
        doc["mc"] = {"draws": n_mc, "options": mc_base, "modes": stats, "sweep": sweep,
                     "robust_sweep": rsweep,
                     "median": summarise_mc(stats, sweep, rsweep, "median_m_per_s"),
                     "p95": summarise_mc(stats, sweep, rsweep, "p95_m_per_s")}
    doc["runs"] = {"epac_sil": sum(1 for key in done if key[0] != "mc"),
                   "epac_mc_draws": n_mc * (len(MODES) + len(SWEEPS) * len(grid))}
    doc["elapsed_s"] = time.monotonic() - start
    sys.stdout.write(format_markdown(doc) if args.markdown else format_text(doc))
    print(f"\n{doc['runs']['epac_sil']} epac-sil runs, {doc['runs']['epac_mc_draws']} "
          f"epac-mc runs, {doc['elapsed_s']:.0f} s wall on {args.jobs} job(s)")
    if args.json is not None:
        try:
            args.json.write_text(json.dumps(json_safe(doc), indent=1, allow_nan=False) + "\n",
                                 encoding="utf-8")
        except OSError as exc:
            raise BadInput(f"cannot write {args.json}: {exc.strerror}") from None
    return EXIT_OK


def run(argv: Sequence[str] | None = None) -> int:
    """The CLI, returning the exit status (for tests)."""
    argv = list(sys.argv[1:] if argv is None else argv)

    def body(args: argparse.Namespace) -> int:
        args.argv = argv
        return _body(args)
    return run_main(PROG, build_parser, body, argv)


def main() -> None:
    """Console entry point ``epac-compare``."""
    sys.exit(run())


if __name__ == "__main__":
    main()
