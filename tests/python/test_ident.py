"""epac-ident: the plan stays inside the travel and the budget, and the
static fit recovers known parameters from synthetic holds (with their
intervals), and flags an axis outside the model class."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from epac_tools import ident
from epac_tools.cli import BadInput

#: the paper's Table 1 (docs/model.md): f_m, f_M [N], v_s [m/s], sigma2 [N s/m]
PAPER = {"fc": 50.0, "fs": 200.0, "vs": 1.0e-3, "sigma2": 0.4}


def holds(params: dict, rng: np.random.Generator, noise_n: float, delta: float = 2.0,
          load: float = 0.0, speeds: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Holds at log-spaced speeds both ways, each force a mean over the hold
    with a measurement noise of noise_n [N]."""
    if speeds is None:
        speeds = np.geomspace(params["vs"] / 5.0, 2.0, 12)
    v = np.concatenate([speeds, -speeds])
    f = ident.stribeck_force(v, params["fc"], params["fs"], params["vs"], params["sigma2"],
                             delta, load)
    return v, f + rng.normal(0.0, noise_n, v.shape)


@pytest.mark.parametrize("travel,vmax", [((-0.25, 0.25), 1.0), ((0.0, 0.05), 0.2),
                                         ((-1.0, 1.0), 2.0)])
def test_plan_stays_inside_the_travel_and_the_budget(travel, vmax):
    lim = ident.PlanLimits(travel[0], travel[1], 1000.0, vmax, margin_m=0.005)
    segs = ident.make_plan(lim)
    assert ident.plan_inside(segs, lim)
    assert sum(s.duration_s for s in segs) <= lim.budget_s
    # every hold speed in both directions, holds out and back in pairs
    held = [s.value for s in segs if s.kind == "hold"]
    assert len(held) >= 4 and len(held) % 2 == 0
    assert sorted(held) == sorted(-q for q in held)
    assert all(abs(s.value) <= vmax for s in segs if s.kind == "hold")
    # each hold's distance is what its speed and time give
    a = lim.a_max_m_per_s2
    for s in segs:
        if s.kind == "hold":
            v = abs(s.value)
            steady = s.duration_s - 2.0 * v / a
            assert abs(s.x_end_m - s.x_start_m) == pytest.approx(v * v / a + v * steady)
    assert {s.kind for s in segs} == {"probe", "presliding", "reversal", "breakaway", "creep",
                                      "hold", "accel"}
    # the mass probe comes first: out and back to where it began, within the
    # travel, at no more than 0.4 v_max
    probe = segs[0]
    assert probe.kind == "probe" and [s.kind for s in segs].count("probe") == 1
    assert probe.x_start_m == probe.x_end_m
    reach = probe.x_start_m + ident.probe_reach_m(probe, lim)
    assert travel[0] + lim.margin_m <= reach <= travel[1] - lim.margin_m
    assert 0.0 < probe.value <= 0.4 * vmax
    # an acceleration segment peaks at 0.8 v_max at most
    for s in segs:
        if s.kind == "accel":
            dist = abs(s.x_end_m - s.x_start_m)
            assert math.sqrt(abs(s.value) * dist) <= 0.8 * vmax * (1 + 1e-9)
    # the force segments come last: the ramps and the reversal below f_m
    # (no sliding outlasts them), then a break-away ramp each way at each
    # rate, then a creep ramp each way
    kinds = [s.kind for s in segs]
    first_force = kinds.index("presliding")
    assert all(k in ident.FORCE_KINDS for k in kinds[first_force:])
    assert all(abs(s.value) < 1.0 for s in segs[first_force:]
               if s.kind in ("presliding", "reversal"))
    bks = [s for s in segs if s.kind == "breakaway"]
    assert [s.value for s in bks] == [ident.BREAKAWAY_CAP_FC, -ident.BREAKAWAY_CAP_FC] * len(
        ident.BREAKAWAY_DURATIONS_S)
    assert [s.duration_s for s in bks] == [d for d in ident.BREAKAWAY_DURATIONS_S
                                           for _ in (1, -1)]
    assert kinds[-2:] == ["creep", "creep"]
    assert [s.value for s in segs[-2:]] == [ident.CREEP_START_REL, -ident.CREEP_START_REL]
    # the slowest hold is v_min; every hold moves settle_m (and at least
    # 0.5 s) at its speed before a steady part of 0.25 s or more
    assert min(abs(q) for q in held) == pytest.approx(lim.v_min_m_per_s)
    for s in segs:
        if s.kind == "hold":
            v = abs(s.value)
            steady = s.duration_s - 2.0 * v / a
            assert ident.hold_settle_s(v, lim) == max(0.5, lim.settle_m / v)
            assert steady >= ident.hold_settle_s(v, lim) + 0.25


def test_plan_refuses_what_cannot_run():
    with pytest.raises(BadInput, match="travel"):
        ident.make_plan(ident.PlanLimits(0.0, 0.001, 100.0, 1.0, margin_m=0.001))
    with pytest.raises(BadInput, match="budget"):
        ident.make_plan(ident.PlanLimits(-1.0, 1.0, 100.0, 1.0, budget_s=5.0))
    with pytest.raises(BadInput):
        ident.make_plan(ident.PlanLimits(-1.0, 1.0, -1.0, 1.0))
    with pytest.raises(BadInput):
        ident.make_plan(ident.PlanLimits(-1.0, 1.0, 100.0, math.nan))
    with pytest.raises(BadInput, match="v_min"):
        ident.make_plan(ident.PlanLimits(-1.0, 1.0, 100.0, 1.0, v_min_m_per_s=0.9))


def test_static_fit_recovers_the_paper_map():
    rng = np.random.default_rng(7)
    v, f = holds(PAPER, rng, noise_n=0.5)
    fit = ident.fit_static(v, f)
    # f_m, f_M, v_s within 3 %; sigma2 (0.8 N at the fastest hold against
    # 0.5 N of noise) within 0.1 N s/m; each inside its own interval
    for k, want in PAPER.items():
        if k == "sigma2":
            assert fit.value[k] == pytest.approx(want, abs=0.1)
        else:
            assert fit.value[k] == pytest.approx(want, rel=0.03), k
        lo, hi = fit.ci95[k]
        assert lo < fit.value[k] < hi
    assert fit.model_class_ok, fit.notes
    assert fit.rms_residual_n == pytest.approx(0.5, rel=0.6)


def test_static_intervals_cover_the_truth_about_95_percent():
    rng = np.random.default_rng(11)
    covered = {k: 0 for k in PAPER}
    n = 60
    for _ in range(n):
        v, f = holds(PAPER, rng, noise_n=2.0)
        fit = ident.fit_static(v, f)
        for k, want in PAPER.items():
            lo, hi = fit.ci95[k]
            covered[k] += lo <= want <= hi
    # 95 % intervals: over 60 fits at least 80 % must cover (a 1 % tail)
    for k, c in covered.items():
        assert c >= 0.8 * n, (k, c)


def test_static_fit_flags_a_load_and_another_exponent():
    rng = np.random.default_rng(3)
    v, f = holds(PAPER, rng, noise_n=0.5, load=20.0)
    fit = ident.fit_static(v, f)
    assert not fit.model_class_ok
    assert any("load" in n for n in fit.notes)
    assert fit.load_n == pytest.approx(20.0, abs=1.0)
    speeds = np.geomspace(PAPER["vs"] / 5.0, 2.0, 16)
    v, f = holds(PAPER, rng, noise_n=0.05, delta=0.7, speeds=speeds)
    fit = ident.fit_static(v, f, np.full(v.shape, 0.05))
    assert not fit.model_class_ok
    assert any("chi^2" in n for n in fit.notes)
    # the same holds on the model's own curve pass the chi^2 test
    v, f = holds(PAPER, rng, noise_n=0.05, speeds=speeds)
    fit = ident.fit_static(v, f, np.full(v.shape, 0.05))
    assert fit.model_class_ok, fit.notes


def test_static_fit_without_errors_has_the_runs_test():
    """Without the holds' errors only the order of the residuals' signs can
    tell a misfit: a curve far from the model's (exponent 0.5) over many
    holds gives long runs."""
    rng = np.random.default_rng(9)
    speeds = np.geomspace(PAPER["vs"] / 5.0, 2.0, 40)
    v, f = holds(PAPER, rng, noise_n=0.01, delta=0.5, speeds=speeds)
    fit = ident.fit_static(v, f)
    assert not fit.model_class_ok
    assert any("runs test" in n or "sigma2" in n for n in fit.notes), fit.notes


def test_static_fit_refuses_too_little_data():
    v = np.array([0.1, 0.2, -0.1, -0.2])
    with pytest.raises(BadInput):
        ident.fit_static(v, v)
    with pytest.raises(BadInput):
        ident.fit_static(np.array([0.1, np.nan] * 5), np.ones(10))


def test_cli_plan_and_fit(tmp_path, capsys):
    assert ident.run(["plan", "--travel=-0.25:0.25", "--force-max", "1000",
                      "--v-max", "1", "--json"]) == 0
    segs = json.loads(capsys.readouterr().out)
    assert segs and all(-0.25 <= s["x_end_m"] <= 0.25 for s in segs)
    rng = np.random.default_rng(5)
    v, f = holds(PAPER, rng, noise_n=0.5)
    csv = tmp_path / "holds.csv"
    np.savetxt(csv, np.column_stack([v, f]), delimiter=",", header="v,f", comments="")
    out = tmp_path / "static.json"
    assert ident.run(["fit-static", str(csv), "-o", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["model_class_ok"] is True
    assert doc["params"]["fc"]["value"] == pytest.approx(50.0, rel=0.03)
    assert len(doc["params"]["fs"]["ci95"]) == 2
    # a bad file: a clear error, exit 2, and no JSON written
    bad = tmp_path / "bad.csv"
    bad.write_text("v,f\n1,2\nx,y\n")
    out2 = tmp_path / "none.json"
    assert ident.run(["fit-static", str(bad), "-o", str(out2)]) == 2
    assert not out2.exists()
    assert "epac-ident: error" in capsys.readouterr().err
    empty = tmp_path / "empty.csv"
    empty.write_text("v,f\n")
    assert ident.run(["fit-static", str(empty), "-o", str(out2)]) == 2
    assert "no holds" in capsys.readouterr().err and not out2.exists()


def test_profile_moves_as_the_plan_says():
    """The set-points of the plan: the travel of v_d over each segment is the
    segment's distance, every segment ends at standstill, |v_d| and
    |dv_d/dt| stay within v_max and the segment's acceleration, and dv_d/dt
    is the slope of v_d."""
    lim = ident.PlanLimits(-0.25, 0.25, 500.0, 1.0, settle_m=5e-3)
    segs = ident.make_plan(lim)
    t, vd, acc = ident.profile(segs, lim, 1000.0)
    assert t.size == vd.size == acc.size and np.all(np.diff(t) > 0)
    assert np.max(np.abs(vd)) <= lim.v_max_m_per_s
    assert np.max(np.abs(acc)) <= lim.a_max_m_per_s2 + 1e-12
    k = 0
    edge = np.zeros(t.size, dtype=bool)       # a segment's first sample
    for s in segs:
        n = int(round(s.duration_s * 1000.0))
        edge[k] = True
        dist = float(np.sum(vd[k:k + n]) * 1e-3)
        assert dist == pytest.approx(s.x_end_m - s.x_start_m, abs=2e-3 * abs(s.value) + 1e-6)
        assert abs(vd[k]) <= lim.a_max_m_per_s2 * 1e-3 + 1e-12    # starts from rest
        k += n
    assert k == t.size
    slope = np.diff(vd) / 1e-3
    smooth = (np.diff(acc) == 0) & ~edge[1:]
    assert np.allclose(slope[smooth], acc[1:][smooth], atol=1e-6)
    with pytest.raises(BadInput, match="rate"):
        ident.profile(segs, lim, 0.0)


def test_breakaway_ramps_rise_to_their_cap():
    """A break-away ramp rises from 0 over its whole segment to 5 f_m, or to
    0.9 of the force limit when that is lower, with its sign."""
    lim = ident.PlanLimits(-0.25, 0.25, 500.0, 1.0)
    up, down = [s for s in ident.make_plan(lim) if s.kind == "breakaway"][:2]
    f = ident.force_profile(up, 50.0, 1000.0, force_max_n=1000.0)
    assert f[0] == 0.0 and np.all(np.diff(f) > 0)
    assert f[-1] == pytest.approx(5.0 * 50.0, rel=2e-3)
    f = ident.force_profile(down, 50.0, 1000.0, force_max_n=100.0)
    assert np.all(np.diff(f) < 0) and f[-1] == pytest.approx(-0.9 * 100.0, rel=2e-3)


def test_a_creep_ramp_starts_below_the_onset_and_rises_slowly_to_its_top():
    """A creep ramp rises at the 4 s break-away ramp's rate to 0.9 of the
    onset it is given, then on to 4.2 f_m (under the break-away cap) by
    the end of its slow part, and back to 0; without an onset it is
    refused."""
    lim = ident.PlanLimits(-0.25, 0.25, 500.0, 1.0)
    up, down = [s for s in ident.make_plan(lim) if s.kind == "creep"]
    rate = 1000.0
    f = ident.force_profile(up, 50.0, rate, force_max_n=1000.0, onset_n=60.0)
    assert f.size == int(round(up.duration_s * rate))
    fast = 5.0 * 50.0 / 4.0                  # the 4 s ramp's rate [N/s]
    rise = int(round(54.0 / fast * rate))
    assert np.diff(f[:rise]) == pytest.approx(np.full(rise - 1, fast / rate), rel=1e-6)
    slow = np.diff(f[rise + 2:int(ident.CREEP_S * rate) - 2]) * rate
    assert slow == pytest.approx(np.full(slow.size, (4.2 * 50.0 - 54.0)
                                         / (ident.CREEP_S - 54.0 / fast)), rel=1e-6)
    assert np.max(f) == pytest.approx(4.2 * 50.0, rel=1e-3)
    assert f[-1] == pytest.approx(0.0, abs=1.0) and np.all(f >= 0.0)
    # the other way, and the cap of the force limit
    g = ident.force_profile(down, 50.0, rate, force_max_n=150.0, onset_n=-60.0)
    assert np.all(g <= 0.0) and np.min(g) == pytest.approx(-0.9 * 150.0, rel=1e-3)
    with pytest.raises(BadInput, match="onset"):
        ident.force_profile(up, 50.0, rate, force_max_n=1000.0)


def test_force_profile_ramps_and_reverses_below_f_m():
    lim = ident.PlanLimits(-0.25, 0.25, 500.0, 1.0)
    segs = [s for s in ident.make_plan(lim) if s.kind in ("presliding", "reversal")]
    for s in segs:
        f = ident.force_profile(s, 50.0, 1000.0)
        assert f.size == int(round(s.duration_s * 1000.0))
        assert f[0] == 0.0 and abs(f[-1]) < 0.01 * 50.0
        assert np.max(np.abs(f)) == pytest.approx(abs(s.value) * 50.0, rel=2e-3)
        assert np.max(np.abs(f)) < 50.0
    rev = next(s for s in segs if s.kind == "reversal")
    f = ident.force_profile(rev, 50.0)
    assert f.max() > 0.0 > f.min()                      # both ways
    with pytest.raises(ValueError):
        ident.force_profile(ident.make_plan(lim)[0], 50.0)
    with pytest.raises(BadInput):
        ident.force_profile(segs[0], 0.0)
