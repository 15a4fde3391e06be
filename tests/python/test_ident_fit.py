"""epac-ident fit: the static map and the mass from the CAN log of an
identification run, on SIL runs of the plan against seeded plants whose
parameters the test knows, and the screening of holds that did not slide
steadily."""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

from epac_tools import ident, ident_fit
from epac_tools.cli import BadInput
from epac_tools.protocol import load_dbc

ROOT = Path(__file__).resolve().parents[2]
SIL = ROOT / "build" / "bin" / "epac-sil"

#: the plan every run here uses: +-0.25 m, 500 N, 1 m/s, 1 m/s^2, holds
#: settled over 5 mm (the softest plant's pre-sliding range is 2.7 mm)
LIMITS = ident.PlanLimits(-0.25, 0.25, 500.0, 1.0, settle_m=5.0e-3)


#: how close each estimate must be, or its interval's half-width if that
#: is wider (the fit then says it knows less: sigma2, whose effect at
#: 0.24 m/s is comparable to the 0.3 % force repeatability, and f_M and v_s
#: where only the dip's tail was seen)
TOLERANCE = {"m": 0.05, "fc": 0.01, "fs": 0.03, "vs": 0.15, "sigma2": 0.1}


def draw_plant(rng: np.random.Generator) -> dict:
    """An axis unlike the paper's: stiff bristles (3e4..3e5 N/m, pre-sliding
    ranges of 0.3..2.7 mm), v_s 2..20 mm/s, every parameter drawn."""
    p = {"m": rng.uniform(5.0, 20.0), "fc": rng.uniform(20.0, 80.0),
         "vs": 10.0 ** rng.uniform(math.log10(2e-3), math.log10(2e-2)),
         "sigma2": rng.uniform(0.2, 2.0), "sigma0": 10.0 ** rng.uniform(4.5, 5.5)}
    p["fs"] = p["fc"] * rng.uniform(1.2, 2.0)
    p["sigma1"] = math.sqrt(p["sigma0"] * p["m"])        # damping ratio 1/2
    return p


@pytest.fixture(scope="module")
def scenario(tmp_path_factory) -> tuple[Path, float]:
    """The plan's velocity set-points as an epac-sil scenario file."""
    if not SIL.exists():
        pytest.fail(f"{SIL} missing: run make first")
    path = tmp_path_factory.mktemp("ident") / "plan.csv"
    t, vd, acc = ident.profile(ident.make_plan(LIMITS), LIMITS)
    np.savetxt(path, np.column_stack([t, vd, acc]), delimiter=",", header="t,vd,vd_dot",
               comments="", fmt="%.9g")
    return path, float(t[-1])


def sil_run(scenario: tuple[Path, float], plant: dict, out: Path) -> Path:
    """The plan in the PI mode on the plant, telemetry at the control rate,
    the noisy encoder of make compare; the bus log's path."""
    path, duration = scenario
    args = [str(SIL), "--paper", "--scenario", f"file:{path}", "--duration", f"{duration:.6f}",
            "--mode", "pi", "--set", "telemetry_hz=1000", "--set", "sensor.noise=1e-3",
            "--set", "sensor.res=1e-6", "--out", str(out)]
    for k, v in plant.items():
        args += ["--set", f"plant.{k}={v:.9g}"]
    subprocess.run(args, check=True, capture_output=True, timeout=300)
    return out / "bus.log"


def test_twenty_plants_are_identified_within_their_intervals(scenario, tmp_path):
    """20 seeded plants: every log fits; the 95 % intervals of m, f_m and
    sigma2 cover the truth in at least 18 of 20 plants, those of f_M and
    v_s (where the dip was seen) in at least 14 of the plants where they
    are given, and every value is within TOLERANCE of the truth or within
    1.5 times its interval's half-width when that is wider.  The
    plants where the dip lies below the slowest steady hold report f_M and
    v_s as not identified, with the reason, rather than a number."""
    db = load_dbc()
    rng = np.random.default_rng(2026)
    inside = {k: 0 for k in ("m", "fc", "fs", "vs", "sigma2")}
    given = dict(inside)
    for i in range(20):
        plant = draw_plant(rng)
        doc, _ = ident_fit.fit_log(sil_run(scenario, plant, tmp_path / f"p{i}"), db,
                                   settle_m=LIMITS.settle_m)
        assert set(doc["params"]) == set(ident_fit.PARAM_NAMES)
        for k in inside:
            p = doc["params"][k]
            if p["value"] is None:
                assert k in ("fs", "vs") and p["ci95"] is None
                assert any("not identified" in n for n in doc["not_identified"])
                continue
            given[k] += 1
            lo, hi = p["ci95"]
            inside[k] += lo <= plant[k] <= hi
            tol = max(TOLERANCE[k] * plant[k], 1.5 * (hi - lo) / 2.0)
            assert abs(p["value"] - plant[k]) <= tol, (i, k, p, plant)
        for k in ("sigma0", "sigma1", "kba"):
            assert doc["params"][k]["value"] is None       # no pre-sliding in these logs
    print("inside / given:", inside, given)
    for k in ("m", "fc", "sigma2"):
        assert given[k] == 20 and inside[k] >= 18, (k, inside, given)
    for k in ("fs", "vs"):
        assert given[k] >= 15 and inside[k] >= given[k] - 6, (k, inside, given)


def test_cli_fit_writes_ident_json_and_the_stribeck_map(scenario, tmp_path, capsys):
    plant = {"m": 10.0, "fc": 50.0, "fs": 75.0, "vs": 5e-3, "sigma2": 0.4,
             "sigma0": 1e5, "sigma1": 300.0}
    log = sil_run(scenario, plant, tmp_path / "run")
    out = tmp_path / "fit"
    rc = ident.run(["fit", str(log), "-o", str(out), "--settle", "5e-3"])
    text = capsys.readouterr().out
    doc = json.loads((out / "ident.json").read_text())
    assert rc == (0 if doc["model_class_ok"] else 1)
    for k in ident_fit.PARAM_NAMES:
        assert {"value", "ci95", "segment"} <= set(doc["params"][k])
    assert doc["params"]["fc"]["value"] == pytest.approx(50.0, rel=0.005)
    assert doc["params"]["m"]["value"] == pytest.approx(10.0, rel=0.05)
    assert isinstance(doc["model_class_ok"], bool) and isinstance(doc["model_class_notes"], list)
    # the slow holds below the dip stuck and slipped: reported, not fitted
    assert doc["holds_left_out"] >= 1 and "left out" in text
    png = (out / "stribeck.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10000


def _series(t, vd, v, u):
    return {"tA": t, "vd": vd, "v": v, "tB": t, "u": u}


def test_holds_that_did_not_slide_steadily_are_left_out():
    """Three holds of 3 s at 1 kHz: one steady, one whose mean velocity is
    20 % short of its set-point (stick-slip), one whose force still drifts
    (a bristle state settling); only the first counts, the others say why."""
    rng = np.random.default_rng(3)
    t = np.arange(9000) * 1e-3
    vd = np.repeat([0.05, 0.01, -0.02], 3000)
    v = vd + rng.normal(0.0, 1e-3, t.size)
    v[3000:6000] *= 0.8
    u = np.sign(vd) * 50.0 + rng.normal(0.0, 1.0, t.size)
    u[6000:] += np.linspace(0.0, -5.0, 3000)                 # drifting
    holds = ident_fit.find_holds(_series(t, vd, v, u), settle_m=1e-3)
    assert [h.used for h in holds] == [True, False, False]
    assert "off its set-point" in holds[1].why and "drifting" in holds[2].why
    assert holds[0].f == pytest.approx(50.0, abs=0.1)
    assert 0.0 < holds[0].f_se < 0.1


def test_ramps_split_where_the_set_point_changes_sign():
    """A set-point going from +0.2 to -0.2 m/s at 1 m/s^2 is two ramps
    (the friction flips at v = 0), each with its own velocity change."""
    t = np.arange(1000) * 1e-3
    vd = np.round((0.2 - 1.0 * np.clip(t - 0.3, 0.0, 0.4)) / 1e-5) * 1e-5
    ramps = ident_fit.find_ramps({"tA": t, "vd": vd})
    assert len(ramps) == 2
    assert ramps[0].dv == pytest.approx(-0.2, abs=2e-3)
    assert ramps[1].dv == pytest.approx(-0.2, abs=2e-3)
    assert all(r.accel == pytest.approx(-1.0, rel=0.02) for r in ramps)


def test_a_log_without_telemetry_is_an_error(tmp_path):
    log = tmp_path / "other.log"
    log.write_text("(1.000000) can0 123#0011223344556677\n(1.001000) can0 7FF#00\n")
    with pytest.raises(BadInput, match="no epac telemetry"):
        ident_fit.fit_log(log, load_dbc())
    assert ident.run(["fit", str(log), "-o", str(tmp_path / "o")]) == 2
    assert not (tmp_path / "o" / "ident.json").exists()
