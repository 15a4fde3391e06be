"""ident-sweep: the plants it draws span the identification's ranges, the
SIL gets enough substeps for each, the table counts each goal from the
rows, the comparison after apply runs the identified model on the true
plant, and three seeded plants, run live as the sweep runs them, meet the
goals their runs can reach (the whole sweep's table is the resolution's)."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

from epac_tools import ident_sweep

ROOT = Path(__file__).resolve().parents[2]


def test_the_plants_span_the_ranges_and_are_seeded():
    plants = [ident_sweep.draw_plant(seed) for seed in range(2000, 2400)]
    assert ident_sweep.draw_plant(2026) == ident_sweep.draw_plant(2026)
    col = {k: np.array([p[k] for p in plants]) for k in plants[0]}
    assert 0.5 <= col["m"].min() and col["m"].max() <= 50.0
    assert 1.0 <= col["fc"].min() and col["fc"].max() <= 200.0
    ratio = col["fs"] / col["fc"]
    assert 1.2 <= ratio.min() and ratio.max() <= 4.0
    assert 1e-4 <= col["vs"].min() and col["vs"].max() <= 1e-2
    assert 0.1 <= col["sigma2"].min() and col["sigma2"].max() <= 50.0
    reach = col["fs"] / col["sigma0"]
    assert 1e-5 <= reach.min() and reach.max() <= 1e-2
    zeta = col["sigma1"] / (2.0 * np.sqrt(col["sigma0"] * col["m"]))
    assert 0.1 <= zeta.min() and zeta.max() <= 1.0
    assert 0.3 <= col["kba"].min() and col["kba"].max() <= 0.9
    # the draws reach into each range's ends (log-uniform: a decade each)
    assert col["m"].min() < 1.0 and col["m"].max() > 25.0
    assert reach.min() < 3e-5 and reach.max() > 3e-3


def test_substeps_keep_the_rk4_step_inside_its_region():
    """The sliding bristles relax at sigma0 |v| / f_m: the substeps keep h
    times that (at 1.5 m/s) within 2, and never fewer than the SIL's 10."""
    soft = {"m": 10.0, "fc": 50.0, "sigma0": 1e4, "sigma1": 300.0, "sigma2": 1.0}
    assert ident_sweep.substeps(soft) == 10
    stiff = dict(soft, sigma0=6e6, fc=36.0)
    n = ident_sweep.substeps(stiff)
    assert 6e6 * 1.5 / 36.0 / (1000.0 * n) <= 2.0 < 6e6 * 1.5 / 36.0 / (1000.0 * (n - 1))


def _row(seed, errs, stop="plan done", axis=60.0):
    plant = ident_sweep.draw_plant(seed)
    params = {k: (None if e is None else (plant[k] + e if k == "kba" else plant[k] * (1 + e)))
              for k, e in errs.items()}
    return {"seed": seed, "plant": plant, "params": params, "ci95": {}, "stop_reason": stop,
            "axis_s": axis, "wall_s": 5.0}


def test_the_table_counts_each_goal_from_the_rows():
    good = {"m": 0.01, "fc": 0.001, "fs": 0.03, "sigma2": 0.02, "vs": 0.1, "sigma0": 0.1,
            "sigma1": 0.3, "kba": 0.05}
    bad = dict(good, m=0.08, kba=None, sigma1=0.9)
    rows = [_row(1, good), _row(2, bad, stop="the drive went to Fault (fault Overspeed)",
                                axis=130.0), {"seed": 3, "plant": {}, "error": "no ident.json"}]
    text = ident_sweep.table(rows)
    lines = {ln.split()[0]: ln for ln in text.splitlines() if ln.strip()}
    assert "1/3" in lines["m"] and "2/3" in lines["fc"]
    assert "1/3" in lines["kba"] and "1/3" in lines["sigma1"]
    assert "1/3" in lines["plan"]                   # one run ended as planned
    assert "no ident.json" in text
    # the miss is starred in its row, the not-identified shown as '-'
    row2 = next(ln for ln in text.splitlines() if ln.startswith("    2"))
    assert "+8.0*" in row2 and " - " in row2
    assert ident_sweep.goal_met("kba", 0.09, {}) and not ident_sweep.goal_met("kba", 0.11, {})
    coarse = {"fs": 1.0, "sigma0": 1.0 / 50e-6}     # 50 counts of pre-sliding
    assert ident_sweep.goal_met("sigma0", 0.4, coarse)
    assert not ident_sweep.goal_met("sigma0", 0.4, {"fs": 1.0, "sigma0": 1.0 / 1e-3})
    assert not ident_sweep.goal_met("m", None, {})


def test_the_comparison_runs_the_identified_model_on_the_true_plant(tmp_path):
    """A bare model name sets the SIL's plant too (epac-sil keeps them
    matched), so the comparison's rows must give the plant's words last: the
    identified row's run then has the true plant and the identified model
    (its summary.json says both)."""
    plant = ident_sweep.draw_plant(2028)
    ident = dict(plant, sigma0=0.5 * plant["sigma0"], sigma1=2.0 * plant["sigma1"],
                 fc=1.1 * plant["fc"])
    res = ident_sweep.compare_after_apply({"plant": plant, "params": ident}, tmp_path)
    assert "error" not in res, res
    doc = json.loads((tmp_path / "compare.json").read_text())
    row = next(r for r in doc["rows"] if r["name"] == "ident")
    argv = row["modes"]["robust"]["argv"]
    out = tmp_path / "run"
    r = subprocess.run([str(ROOT / "build" / "bin" / "epac-sil"), *argv[1:], "--duration", "1.5",
                        "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    params = json.loads((out / "summary.json").read_text())["params"]
    for k in ("sigma0", "sigma1", "fc", "m"):
        assert params[f"plant.{k}"] == pytest.approx(plant[k], rel=1e-6), k
    assert params["sigma0"] == pytest.approx(ident["sigma0"], rel=1e-6)
    assert params["sigma1"] == pytest.approx(ident["sigma1"], rel=1e-6)
    assert params["fc"] == pytest.approx(ident["fc"], rel=1e-6)
    # the substeps the live run gives this plant
    assert argv[argv.index("--substeps") + 1] == str(ident_sweep.substeps(plant))


#: seeded plants of the sweep, live in CI: the figures each must reach
#: (the goals of ident_sweep.GOAL_*; each plant's the ones its run reaches in
#: every run measured, the machine loaded or not: 2028 a wide Stribeck dip
#: the holds see, 2039 and 2032 narrow ones only the break-away ramps show;
#: 2032's v_s, from the ramps' onsets, came within -13 % .. +0.5 % on an idle
#: machine and +44 % once under CI's load, so it is the sweep's, not CI's;
#: so is its sigma1: +18 % .. +23 % in refits of one of its logs, within
#: 50 % in one live run, -60 % in another under CI's load)
LIVE_SEEDS = {
    2028: ("m", "fc", "fs", "vs", "sigma0", "kba"),
    2032: ("m", "fc", "fs", "sigma0", "kba"),
    2039: ("m", "fc", "fs", "sigma0", "kba"),
}


@pytest.mark.parametrize("seed", sorted(LIVE_SEEDS))
def test_a_seeded_live_plant_meets_the_goals(seed, tmp_path):
    """ident-sweep's own run of one seed: a live SIL at --rtf 10 --keep-step
    with the drive's model at the paper's defaults, epac-ident run within
    +-0.25 m, 5 f_M, 1 m/s: the plan ends as planned, within the axis time,
    with no fault, each figure listed within its goal and the truth inside
    the intervals of those of f_M, v_s and sigma0 listed."""
    if not ident_sweep.SIL.exists():
        pytest.fail(f"{ident_sweep.SIL} missing: run make first")
    row = ident_sweep.run_one(seed, tmp_path / f"seed{seed}", 10.0)
    assert "error" not in row, row.get("error")
    assert row["stop_reason"] == "plan done" and not row["faults"], row
    assert row["axis_s"] <= ident_sweep.GOAL_AXIS_S
    errs = ident_sweep.errors(row)
    missed = {k: errs[k] for k in LIVE_SEEDS[seed]
              if not ident_sweep.goal_met(k, errs[k], row["plant"])}
    assert not missed, (missed, row["params"], row["plant"])
    for k in ("fs", "vs", "sigma0"):
        if k not in LIVE_SEEDS[seed]:
            continue
        lo, hi = row["ci95"][k]
        assert lo <= row["plant"][k] <= hi, (k, row["ci95"][k], row["plant"][k])
