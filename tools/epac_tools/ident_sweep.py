"""ident-sweep: epac-ident run on seeded random plants of live SILs, each
estimate against the plant's truth (docs/tools.md "epac-ident", the table
of figures).

Each seed draws one plant from the ranges the identification must cover
(``draw_plant``), starts ``epac-sil --live --bus socketcand:0`` on it with
the drive's model at the paper's defaults (so wrong), runs ``epac-ident
run`` within +-0.25 m, force_max 5 f_M and v_max 1 m/s, and reads the
ident.json it wrote.  The table has a row per plant (its seed, the error of
each parameter, the axis time, how the run ended) and the figures: how many
plants meet each goal, and the median error.  Every row's folder keeps the
SIL's output, the log and the PNGs; ``repro.sh`` there runs it again.

    tools/ident-sweep --seeds 2026:2046 --rtf 10 --jobs 2 -o build/ident-sweep
"""

from __future__ import annotations

import argparse
import json
import math
import shlex
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Sequence

import numpy as np

from .cli import ArgumentParser, BadInput, run_main

PROG = "ident-sweep"
ROOT = Path(__file__).resolve().parents[2]
SIL = ROOT / "build" / "bin" / "epac-sil"
IDENT = Path(sys.executable).with_name("epac-ident")

#: the goals: relative error within (m, f_m, f_M, sigma2 also a median
#: within 2 %), k_ba absolute
GOAL_REL = {"m": 0.05, "fc": 0.05, "fs": 0.05, "sigma2": 0.05, "vs": 0.2, "sigma0": 0.2,
            "sigma1": 0.5}
GOAL_MEDIAN = {"m": 0.02, "fc": 0.02, "fs": 0.02, "sigma2": 0.02}
GOAL_KBA_ABS = 0.1
#: sigma0 within this where the pre-sliding range is under RANGE_COUNTS
#: encoder counts
GOAL_SIGMA0_COARSE = 0.5
RANGE_COUNTS = 100
ENC_RES_M = 1e-6
#: the axis time of the whole plan [s]
GOAL_AXIS_S = 120.0


def _log_uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(10.0 ** rng.uniform(math.log10(lo), math.log10(hi)))


def draw_plant(seed: int) -> dict:
    """One plant of the ranges: m 0.5..50 kg, f_m 1..200 N, f_M/f_m
    1.2..4, v_s 1e-4..1e-2 m/s, sigma2 0.1..50 N s/m (each log-uniform but
    the ratio), a pre-sliding range f_M/sigma0 of 10 um..10 mm (log-uniform),
    sigma1 from a bristle damping ratio of 0.1..1 (sigma1 = 2 zeta
    sqrt(sigma0 m)), k_ba 0.3..0.9."""
    rng = np.random.default_rng(seed)
    p = {"m": _log_uniform(rng, 0.5, 50.0), "fc": _log_uniform(rng, 1.0, 200.0)}
    p["fs"] = p["fc"] * float(rng.uniform(1.2, 4.0))
    p["vs"] = _log_uniform(rng, 1e-4, 1e-2)
    p["sigma2"] = _log_uniform(rng, 0.1, 50.0)
    p["sigma0"] = p["fs"] / _log_uniform(rng, 1e-5, 1e-2)
    p["sigma1"] = 2.0 * float(rng.uniform(0.1, 1.0)) * math.sqrt(p["sigma0"] * p["m"])
    p["kba"] = float(rng.uniform(0.3, 0.9))
    return p


#: the SIL's RK4 step: h |lambda| within this (sil/sil_plant.h's limit is
#: 2.5), lambda the fastest of the plant's rates, at the speeds up to
#: V_REF_M_PER_S
RK4_H_LAMBDA = 2.0
V_REF_M_PER_S = 1.5


def substeps(plant: dict, rate_hz: float = 1000.0) -> int:
    """The SIL's substeps for the plant: its bristles in sliding relax at
    sigma0 |v| / f_ss(v) (eq. (2): dz/dt = v - sigma0 |v| z / f_ss), up to
    sigma0 V_REF / f_m, and ring at the roots of m s^2 + (sigma1 + sigma2) s
    + sigma0 at rest; the SIL checks only the second (at least 10, its
    default)."""
    slide = plant["sigma0"] * V_REF_M_PER_S / plant["fc"]
    tr = (plant["sigma1"] + plant["sigma2"]) / plant["m"]
    ring = 0.5 * tr + math.sqrt(max(0.25 * tr * tr - plant["sigma0"] / plant["m"], 0.0)) \
        if 0.25 * tr * tr > plant["sigma0"] / plant["m"] else math.sqrt(plant["sigma0"]
                                                                      / plant["m"])
    return max(10, math.ceil(max(slide, ring) / (rate_hz * RK4_H_LAMBDA)))


def sil_command(plant: dict, out: Path, rtf: float, node: int, extra=()) -> list[str]:
    args = [str(SIL), "--live", "--paper", "--bus", "socketcand:0", "--node", str(node),
            "--rtf", f"{rtf:g}", "--keep-step", "--timeout", "600",
            "--substeps", str(substeps(plant)), "--set", "sensor.noise=1e-3",
            "--set", f"sensor.res={ENC_RES_M:g}", "--param-store", str(out / "store.bin"),
            "--out", str(out / "sil")]
    for k, v in plant.items():
        args += ["--set", f"plant.{k}={v:.9g}"]
    return args + list(extra)


def ident_command(plant: dict, port: int, out: Path, node: int, extra=()) -> list[str]:
    return [str(IDENT), "run", "-i", "socketcand", "-c", "can0", "--bus-kwargs",
            "host=127.0.0.1", f"port={port}", "--node", str(node), "--travel=-0.25:0.25",
            "--force-max", f"{5.0 * plant['fs']:.6g}", "--v-max", "1", "--timeout", "5",
            "-q", "-o", str(out / "id"), *extra]


def run_one(seed: int, out: Path, rtf: float, node: int = 1, extra_sil=(),
            extra_ident=()) -> dict:
    """One plant: the live SIL, the run, the errors."""
    plant = draw_plant(seed)
    out.mkdir(parents=True, exist_ok=True)
    # a run that writes no ident.json must not leave an earlier one to read
    (out / "id" / "ident.json").unlink(missing_ok=True)
    sil_args = sil_command(plant, out, rtf, node, extra_sil)
    sil = subprocess.Popen(sil_args, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           text=True)
    row: dict = {"seed": seed, "plant": plant}
    try:
        line = sil.stdout.readline()
        if "live on socketcand:0" not in line:
            row["error"] = f"the SIL did not start: {line.strip()} {sil.stderr.read()[:300]}"
            return row
        port = int(line.split(" port ")[1].split()[0])
        id_args = ident_command(plant, port, out, node, extra_ident)
        (out / "repro.sh").write_text(
            "#!/bin/sh\n# ident-sweep seed " + str(seed) + "\n"
            + shlex.join(sil_args) + " &\nsleep 1\n# the port: the SIL's first line\n"
            + shlex.join(id_args) + "\n")
        t0 = time.monotonic()
        r = subprocess.run(id_args, capture_output=True, text=True, timeout=1800)
        row["wall_s"] = time.monotonic() - t0
        row["rc"] = r.returncode
        (out / "ident.out").write_text(r.stdout + r.stderr)
    except subprocess.TimeoutExpired:
        row["error"] = "epac-ident run did not end within 1800 s"
        return row
    finally:
        if sil.poll() is None:
            sil.send_signal(signal.SIGINT)
            try:
                sil.wait(20)
            except subprocess.TimeoutExpired:
                sil.kill()
                sil.wait()
    try:
        doc = json.loads((out / "id" / "ident.json").read_text())
    except (OSError, ValueError) as exc:
        row["error"] = f"no ident.json ({exc}); {(out / 'ident.out').read_text()[-300:]}"
        return row
    try:
        live = json.loads((out / "sil" / "summary.json").read_text()).get("live", {})
        row["sil_stalls"] = live.get("stalls")
        row["sil_shifted_s"] = live.get("shifted_s")
    except (OSError, ValueError):
        pass
    row["params"] = {k: v["value"] for k, v in doc["params"].items()}
    row["ci95"] = {k: v["ci95"] for k, v in doc["params"].items()}
    row["model_class_ok"] = doc["model_class_ok"]
    row["notes"] = doc.get("model_class_notes", []) + doc.get("not_identified", [])
    info = doc.get("run", {})
    row["stop_reason"] = info.get("stop_reason")
    # the axis time the run took (the drive's clock, moves and rests
    # included; a run.json without it: the plan's)
    row["axis_s"] = info.get("axis_s", info.get("plan_s"))
    row["plan_s"] = info.get("plan_s")
    row["not_at_rest"] = info.get("not_at_rest", 0)
    row["faults"] = [s["status"] for s in info.get("segments", [])
                     if not s["status"].startswith(("done", "break"))]
    return row


#: the after-apply check: the robust mode on this scenario with the model
#: epac-ident apply writes, against the same with the plant's true values,
#: and against the best PI of epac-compare's sweep, on the same plant
COMPARE_SCENARIO = "sine:0.5:3"
GOAL_APPLY_VS_TRUE = 1.5
GOAL_APPLY_VS_PI = 0.2
COMPARE = Path(sys.executable).with_name("epac-compare")


def model_sets(values: dict) -> list[str]:
    """epac-sil --set words of the model and gains epac-ident apply would
    write for these values (its ``writes``, for the robust mode; k, k_i and
    the mode left to the comparison, which runs every mode and sweeps the
    PI)."""
    from . import ident_apply
    p = argparse.ArgumentParser()
    ident_apply.add_arguments(p)
    args = p.parse_args(["ident.json", "--dry-run"])
    plan, _ = ident_apply.writes({k: v for k, v in values.items() if v is not None}, args)
    return [f"{n}={v:.9g}" for n, v in plan if n not in ("k", "ki", "mode")]


def compare_after_apply(row: dict, out: Path) -> dict:
    """make compare's figures for the plant: rows 'true' (the model the
    plant's values) and 'ident' (what apply writes), robust and best PI."""
    plant = row["plant"]
    # the plant's substeps as in the live run: at --paper's 10 the SIL's
    # plant itself diverges for the stiffest bristles drawn (seed 2033:
    # sigma0 6.2e6 N/m on 0.74 kg), whatever the drive does
    base = ["--scenario", COMPARE_SCENARIO, "--substeps", str(substeps(plant)),
            "--set", "sensor.noise=1e-3", "--set", f"sensor.res={ENC_RES_M:g}"]
    # the plant after the model: a bare model name (--set sigma0=...) sets
    # the SIL's plant too ("keeps the model and the plant matched"), so the
    # plant's words must come last or the identified row runs on a plant
    # made of the identified values
    plant_words = [w for k, v in plant.items() for w in ("--set", f"plant.{k}={v:.9g}")]
    rows = {}
    try:
        rows["true"] = base + [w for q in model_sets(plant) for w in ("--set", q)] + plant_words
        rows["ident"] = (base + [w for q in model_sets(row["params"]) for w in ("--set", q)]
                         + plant_words)
    except Exception as exc:                   # what apply would refuse
        return {"error": f"apply refuses the model: {getattr(exc, 'message', exc)}"}
    argv = [str(COMPARE), "--rows", "true,ident", "--mc", "0", "--jobs", "2",
            "--duration", "10", "--json", str(out / "compare.json")]
    for name, words in rows.items():
        argv += ["--row", name, shlex.join(words)]
    r = subprocess.run(argv, capture_output=True, text=True, timeout=1800)
    if r.returncode != 0:
        return {"error": f"epac-compare exited {r.returncode}: {r.stderr.strip()[-300:]}"}
    doc = json.loads((out / "compare.json").read_text())
    res = {}
    for entry in doc["rows"]:
        robust = entry.get("modes", {}).get("robust", {})
        res[entry["name"]] = {"robust": robust.get("rms_m_per_s")
                              if robust.get("status") == "ok" else None,
                              "best_pi": (entry.get("best_pi") or {}).get("rms_m_per_s")}
    return res


def errors(row: dict) -> dict:
    """Each parameter's error: relative, k_ba's absolute; None where not
    identified."""
    out = {}
    for k, true in row["plant"].items():
        got = row.get("params", {}).get(k)
        if got is None:
            out[k] = None
        elif k == "kba":
            out[k] = got - true
        else:
            out[k] = got / true - 1.0
    return out


def goal_met(k: str, e, plant: dict) -> bool:
    if e is None:
        return False
    if k == "kba":
        return abs(e) <= GOAL_KBA_ABS
    goal = GOAL_REL[k]
    if k == "sigma0" and plant["fs"] / plant["sigma0"] < RANGE_COUNTS * ENC_RES_M:
        goal = GOAL_SIGMA0_COARSE
    return abs(e) <= goal


ORDER = ("m", "fc", "fs", "sigma2", "vs", "sigma0", "sigma1", "kba")


def table(rows: list[dict]) -> str:
    lines = []
    head = f"{'seed':>5} " + " ".join(f"{k:>8}" for k in ORDER) + "   axis s  wall s  end"
    lines.append(head)
    lines.append("-" * len(head))
    for r in rows:
        if "error" in r:
            lines.append(f"{r['seed']:>5} {r['error']}")
            continue
        e = errors(r)
        cells = []
        for k in ORDER:
            if e[k] is None:
                cells.append(f"{'-':>8}")
            else:
                mark = "" if goal_met(k, e[k], r["plant"]) else "*"
                cells.append(f"{(e[k] if k == 'kba' else 100 * e[k]):+7.1f}{mark or ' '}"
                             if k != "kba" else f"{e[k]:+7.2f}{mark or ' '}")
        lines.append(f"{r['seed']:>5} " + " ".join(cells)
                     + f"  {r.get('axis_s') or 0:7.1f}  {r.get('wall_s', 0):6.1f}  "
                     + str(r.get("stop_reason")))
    lines.append("(errors in % of the truth, k_ba absolute; * misses its goal; - not "
                 "identified)")
    lines.append("")
    ok_rows = [r for r in rows if "error" not in r]
    lines.append(f"{'figure':<10} {'goal':<22} {'met':>7} {'median':>9}")
    for k in ORDER:
        es = [errors(r)[k] for r in ok_rows]
        met = sum(goal_met(k, e, r["plant"]) for e, r in zip(es, ok_rows))
        have = [abs(e) for e in es if e is not None]
        med = float(np.median(have)) if have else math.nan
        goal = (f"|e| <= {GOAL_KBA_ABS}" if k == "kba" else
                f"{100 * GOAL_REL[k]:g} %" + (f", median {100 * GOAL_MEDIAN[k]:g} %"
                                              if k in GOAL_MEDIAN else ""))
        lines.append(f"{k:<10} {goal:<22} {met:>3}/{len(rows):<3} "
                     + (f"{med:9.3g}" if k == "kba" else f"{100 * med:8.2f}%"))
    axis = [r.get("axis_s") or math.inf for r in ok_rows]
    lines.append(f"{'axis time':<10} {'<= 120 s':<22} "
                 f"{sum(a <= GOAL_AXIS_S for a in axis):>3}/{len(rows):<3} "
                 f"{float(np.max(axis)) if axis else math.nan:8.1f}s max")
    clean = sum(1 for r in ok_rows if r.get("stop_reason") == "plan done")
    lines.append(f"{'plan done':<10} {'no fault, no travel':<22} {clean:>3}/{len(rows):<3}")
    cmp_rows = [r for r in ok_rows if "compare" in r]
    if cmp_rows:
        lines.append("")
        lines.append(f"after apply, robust on {COMPARE_SCENARIO} (RMS m/s):")
        lines.append(f"{'seed':>5} {'true':>10} {'applied':>10} {'best PI':>10} "
                     f"{'app/true':>9} {'app/PI':>8} {'true/PI':>8}")
        vs_true = vs_pi = true_pi = 0
        for r in cmp_rows:
            c = r["compare"]
            if "error" in c:
                lines.append(f"{r['seed']:>5} {c['error']}")
                continue
            t, a, pi = c["true"]["robust"], c["ident"]["robust"], c["ident"]["best_pi"]
            q1 = a / t if a is not None and t else None
            q2 = a / pi if a is not None and pi else None
            q3 = t / pi if t is not None and pi else None
            vs_true += q1 is not None and q1 <= GOAL_APPLY_VS_TRUE
            vs_pi += q2 is not None and q2 <= GOAL_APPLY_VS_PI
            true_pi += q3 is not None and q3 <= GOAL_APPLY_VS_PI

            def f(x, w=10, p=3):
                return f"{'-':>{w}}" if x is None else f"{x:>{w}.{p}g}"
            lines.append(f"{r['seed']:>5} {f(t)} {f(a)} {f(pi)} {f(q1, 9)} {f(q2, 8)} "
                         f"{f(q3, 8)}")
        lines.append(f"applied <= {GOAL_APPLY_VS_TRUE:g} x true: {vs_true}/{len(cmp_rows)}; "
                     f"applied <= {GOAL_APPLY_VS_PI:g} x best PI: {vs_pi}/{len(cmp_rows)}; "
                     f"(the compensator's own limit) true <= {GOAL_APPLY_VS_PI:g} x best PI: "
                     f"{true_pi}/{len(cmp_rows)}")
    return "\n".join(lines)


def _seeds(text: str) -> list[int]:
    if ":" in text:
        a, b = text.split(":", 1)
        return list(range(int(a), int(b)))
    return [int(x) for x in text.split(",")]


def build_parser() -> argparse.ArgumentParser:
    p = ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=_seeds, default=list(range(2026, 2046)),
                   help="A:B (A..B-1) or a comma list (2026:2046)")
    p.add_argument("--rtf", type=float, default=10.0, help="the live SILs' --rtf (10)")
    p.add_argument("--jobs", type=int, default=2, help="plants at once (2)")
    p.add_argument("-o", "--out", type=Path, default=ROOT / "build" / "ident-sweep")
    p.add_argument("--json", type=Path, default=None, help="also write the rows here")
    p.add_argument("--compare", action="store_true",
                   help="after each run, the robust mode on sine:0.5:3 with the model apply "
                        "writes, against the true model and the best PI (epac-compare)")
    return p


def _body(args: argparse.Namespace) -> int:
    if not SIL.exists():
        raise BadInput(f"{SIL} missing: run make first")
    if not IDENT.exists():
        raise BadInput(f"{IDENT} missing: run make venv first")

    def one(seed: int) -> dict:
        row = run_one(seed, args.out / f"seed{seed}", args.rtf)
        if args.compare and "params" in row:
            row["compare"] = compare_after_apply(row, args.out / f"seed{seed}")
        return row

    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        rows = list(pool.map(one, args.seeds))
    print(table(rows))
    if args.json is not None:
        args.json.write_text(json.dumps(rows, indent=1, default=float) + "\n")
    return 0


def run(argv: Sequence[str] | None = None) -> int:
    return run_main(PROG, build_parser, _body, argv)


if __name__ == "__main__":
    sys.exit(run())
