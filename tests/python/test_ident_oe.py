"""The output-error fit of the pre-sliding parameters: on positions that the
project's plant model gives for known parameters (with an encoder's
quantisation and noise), sigma0 and sigma1 come back within their
intervals from a guess that is off; k_ba is reported as not identified
when the forces never reach its blend; a plant outside the model class is
said to be."""

from __future__ import annotations

import math

import numpy as np
import pytest

from epac_tools import ident_oe
from epac_tools.cli import BadInput

TRUE = {"m": 10.0, "sigma0": 1e5, "sigma1": 300.0, "sigma2": 0.4, "fc": 50.0, "fs": 75.0,
        "vs": 5e-3, "kba": 0.7169}
FIXED = {k: TRUE[k] for k in ("m", "sigma2", "fc", "fs", "vs")}
DT = 1e-3
RES_M = 1e-6


def measured(u: np.ndarray, params: dict, rng: np.random.Generator) -> np.ndarray:
    x, _ = ident_oe.simulate(params, u, DT)
    return np.round((x[:-1] + rng.normal(0.0, 2e-7, u.size)) / RES_M) * RES_M


def segments(params: dict, rng: np.random.Generator) -> list:
    """Ramps at rest to 0.4, 0.7 and -0.9 f_m and back, and a reversal
    +-0.8 f_m: all below break-away (under f_m no sliding lasts)."""
    out = []
    for peak in (0.4, 0.7, -0.9):
        t = np.arange(2000) * DT
        u = peak * params["fc"] * np.where(t < 1.0, t, 2.0 - t)
        out.append(ident_oe.Segment(u, measured(u, params, rng), DT))
    t = np.arange(3000) * DT
    u = 0.8 * params["fc"] * np.sin(2.0 * np.pi * t / 3.0)
    out.append(ident_oe.Segment(u, measured(u, params, rng), DT))
    return out


def test_simulate_is_the_plant_and_refuses_bad_input():
    u = np.full(100, 10.0)
    x, v = ident_oe.simulate(TRUE, u, DT)
    assert x.shape == v.shape == (101,) and x[0] == 0.0
    # at rest under 10 N the bristles hold it: x settles near 10 / sigma0 - z0
    # (z0 = u[0] / sigma0: it starts deflected), v back to ~0
    assert abs(x[-1]) < 1e-6 and abs(v[-1]) < 1e-4
    with pytest.raises(BadInput):
        ident_oe.simulate(dict(TRUE, sigma0=-1.0), u, DT)
    with pytest.raises(BadInput):
        ident_oe.simulate(TRUE, np.array([1.0, np.nan]), DT)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_sigma0_and_sigma1_come_back_from_a_guess_that_is_off(seed):
    rng = np.random.default_rng(seed)
    plant = dict(TRUE, sigma0=TRUE["sigma0"] * rng.uniform(0.5, 2.0),
                 sigma1=TRUE["sigma1"] * rng.uniform(0.5, 2.0))
    segs = segments(plant, rng)
    start = {"sigma0": plant["sigma0"] * 1.6, "sigma1": plant["sigma1"] * 0.5, "kba": 0.5}
    fit = ident_oe.fit_presliding(FIXED, segs, noise_floor_m=3e-7, start=start)
    assert fit.value["sigma0"] == pytest.approx(plant["sigma0"], rel=0.01)
    assert fit.value["sigma1"] == pytest.approx(plant["sigma1"], rel=0.05)
    lo, hi = fit.ci95["sigma0"]
    assert lo < plant["sigma0"] < hi
    # the ramps stay below k_ba f_M: k_ba is not identified, and the fit says why
    assert fit.value["kba"] is None and fit.ci95["kba"] is None
    assert any("not identified" in n and "k_ba >" in n for n in fit.notes)
    assert fit.model_class_ok and fit.rms_residual_m < 1e-6


def test_a_plant_outside_the_model_class_is_reported():
    """Positions with a backlash-like dead band the model cannot make: the
    residual stays far above the noise floor, and the fit says so."""
    rng = np.random.default_rng(7)
    segs = segments(TRUE, rng)
    for s in segs:
        s.x = s.x + 5e-5 * np.sign(s.u)              # 50 um of dead band
    fit = ident_oe.fit_presliding(FIXED, segs, noise_floor_m=3e-7)
    assert not fit.model_class_ok
    assert any("not the model's" in n for n in fit.notes)


def test_the_fit_refuses_what_it_cannot_use():
    with pytest.raises(BadInput, match="no pre-sliding"):
        ident_oe.fit_presliding(FIXED, [])
    with pytest.raises(BadInput, match="needs vs"):
        ident_oe.fit_presliding({k: v for k, v in FIXED.items() if k != "vs"},
                                segments(TRUE, np.random.default_rng(1)))


# ---- the break-away ramps --------------------------------------------------

#: a plant whose Stribeck dip (v_s 1 mm/s) no velocity hold shows, with its
#: pre-sliding range f_M / sigma0 of 1 mm and k_ba f_M below f_m
NARROW = {"m": 10.0, "sigma0": 7.5e4, "sigma1": 2.0 * 0.5 * math.sqrt(7.5e4 * 10.0),
          "sigma2": 1.0, "fc": 50.0, "fs": 75.0, "vs": 1e-3, "kba": 0.6}
BK_DT = 5e-3


def measured_ramp(params: dict, u: np.ndarray, rng) -> tuple:
    """A ramp as the log gives it: the onset at the first measured speed
    (noise 1 mm/s) above the fit's threshold, and the positions up to it;
    censored at its peak when the axis never slid."""
    x, v = ident_oe.simulate(params, u, BK_DT)
    speed = np.abs(v[:-1] + rng.normal(0.0, 1e-3, u.size))
    pos = np.round((x[:-1] + rng.normal(0.0, 2e-7, u.size)) / RES_M) * RES_M
    idx = np.flatnonzero(speed > ident_fit_onset())
    if idx.size == 0:
        k = int(np.argmax(np.abs(u)))
        rate = (u[k] - u[k - 10]) / (10 * BK_DT)
        return ident_oe.Ramp(u[:k + 1], BK_DT, k, float(u[k]), float(rate), True), \
            ident_oe.Segment(u, pos, BK_DT), None
    n = int(idx[0])
    rate = (u[n] - u[n - 10]) / (10 * BK_DT)
    seg = ident_oe.Segment(u[:max(n - 2, 50)], pos[:max(n - 2, 50)], BK_DT)
    return ident_oe.Ramp.from_measured(u, BK_DT, n, float(rate)), seg, float(u[n])


def ident_fit_onset() -> float:
    from epac_tools import ident_fit
    return ident_fit.ONSET_V


def plan_ramps(params: dict, rng) -> tuple[list, list]:
    """The plan's break-away ramps (both ways, both rates) and creep ramps
    on the plant: the ramps and their pre-sliding segments."""
    from epac_tools import ident
    ramps, segs, onsets = [], [], {}
    for dur in ident.BREAKAWAY_DURATIONS_S:
        for sign in (1.0, -1.0):
            seg = ident.Segment("breakaway", "force", sign * ident.BREAKAWAY_CAP_FC, dur, 0, 0)
            r, s, on = measured_ramp(params, ident.force_profile(seg, params["fc"],
                                                                 1.0 / BK_DT), rng)
            ramps.append(r)
            segs.append(s)
            if on is not None:
                onsets[(sign, dur)] = on
    for sign in (1.0, -1.0):
        seg = ident.Segment("creep", "force", sign * ident.CREEP_START_REL,
                            ident.CREEP_S + ident.CREEP_DOWN_S, 0, 0)
        on = onsets[(sign, max(ident.BREAKAWAY_DURATIONS_S))]
        r, s, _ = measured_ramp(params, ident.force_profile(seg, params["fc"], 1.0 / BK_DT,
                                                            onset_n=on), rng)
        ramps.append(r)
        segs.append(s)
    return ramps, segs


def test_a_slower_ramp_breaks_away_nearer_f_m():
    """In the model the onset force rises toward f_M as the ramp slows
    against sigma0 v_s, and lies above f_m: the rate dependence the
    break-away fit reads."""
    onsets = []
    for dur in (0.4, 4.0, 40.0):
        n = int(dur / BK_DT)
        u = 250.0 * np.arange(n) / n
        onsets.append(ident_oe.ramp_onset_n(NARROW, ident_oe.Ramp(u, BK_DT, n - 1,
                                                                  float(u[-1]), 250 / dur)))
    assert NARROW["fc"] < onsets[1] < onsets[2] < NARROW["fs"]
    assert onsets[2] - onsets[1] > 0.1 * (NARROW["fs"] - NARROW["fc"])
    # a plant that never slides gives the ramp's last force
    stuck = dict(NARROW, fc=500.0, fs=600.0)
    r = ident_oe.Ramp(np.linspace(0.0, 100.0, 200), BK_DT, 199, 100.0, 100.0)
    assert ident_oe.ramp_onset_n(stuck, r) == pytest.approx(100.0)


def test_a_censored_ramp_only_penalises_a_model_that_slides_below_its_peak():
    u = np.linspace(0.0, 60.0, 600)
    r = ident_oe.Ramp(u, BK_DT, 599, 60.0, 60.0 / 3.0, censored=True)
    assert ident_oe._bk_residual(dict(NARROW, fc=80.0, fs=100.0), r) == 0.0
    assert ident_oe._bk_residual(dict(NARROW, fc=40.0, fs=45.0), r) < -1.0
    with pytest.raises(BadInput, match="onset"):
        ident_oe.Ramp.from_measured(u, BK_DT, 600, 20.0)


def joint_setup(seed: int, plant: dict = NARROW) -> tuple:
    """What the joint fit starts from in the tests below: the plan's ramps
    on plant (noise from seed), their pre-sliding segments cut where the
    axis slides, the parameters it holds (m, sigma2, f_m), a start with
    sigma0 and sigma1 off by some 10 % and no idea of f_M, v_s or k_ba, and
    the break-away fit from that start."""
    ramps, bk_segs = plan_ramps(plant, np.random.default_rng(seed))
    segs = ident_oe.trim_sliding([ident_oe.Segment(s.u, s.x, BK_DT) for s in bk_segs],
                                 plant["sigma0"] * 14.0 / 15.0)
    fixed = {k: plant[k] for k in ("m", "sigma2", "fc")}
    start = {"sigma0": plant["sigma0"] * 1.1, "sigma1": plant["sigma1"] * 0.9}
    return ramps, segs, fixed, start, ident_oe.fit_breakaway(dict(fixed, **start), ramps)


@pytest.mark.parametrize("seed", [11, 12])
def test_the_joint_fit_finds_f_m_v_s_and_k_ba_from_the_ramps(seed):
    """From sigma0 and sigma1 off by some 10 % and no idea of f_M, v_s or
    k_ba (the holds saw no dip), the onsets' grid and the joint output
    error give all five back, each inside its interval."""
    ramps, segs, fixed, start, bk = joint_setup(seed)
    joint = ident_oe.fit_joint(dict(fixed, **bk.best), segs, ramps, ("fs", "vs"), 1e-6,
                               dict(start, **bk.best))
    v, ci = joint.value, joint.ci95
    assert v["fs"] == pytest.approx(NARROW["fs"], rel=0.05)
    assert v["vs"] == pytest.approx(NARROW["vs"], rel=0.2)
    assert abs(v["kba"] - NARROW["kba"]) < 0.1
    assert v["sigma0"] == pytest.approx(NARROW["sigma0"], rel=0.05)
    for k in ("fs", "vs", "kba", "sigma0"):
        assert ci[k][0] < NARROW[k] < ci[k][1], (k, v[k], ci[k])
    assert max(abs(q) for q in joint.onset_residuals_n) < 0.05 * NARROW["fc"]


def test_the_joint_fit_finds_sigma1_from_a_start_in_another_valley(monkeypatch):
    """A start whose sigma1 is 2.5 times the plant's (the first fit below
    f_m sees the damping only as a lag behind slow ramps): from it alone
    the joint output error settles in another valley of its cost (sigma1
    and v_s far off); from the multiples of it that it also starts from
    (JOINT_SIGMA1_STARTS, the damping ratios' left out), the lowest cost
    is the plant's."""
    monkeypatch.setattr(ident_oe, "JOINT_SIGMA1_ZETAS", ())
    ramps, segs, fixed, start, bk = joint_setup(11)
    off = dict(start, **bk.best, sigma1=NARROW["sigma1"] * 2.5)
    joint = ident_oe.fit_joint(dict(fixed, **bk.best), segs, ramps, ("fs", "vs"), 1e-6, off)
    assert joint.best["sigma1"] == pytest.approx(NARROW["sigma1"], rel=0.05)
    assert joint.best["vs"] == pytest.approx(NARROW["vs"], rel=0.1)
    assert abs(joint.best["kba"] - NARROW["kba"]) < 0.02
    monkeypatch.setattr(ident_oe, "JOINT_SIGMA1_STARTS", (1.0,))
    alone = ident_oe.fit_joint(dict(fixed, **bk.best), segs, ramps, ("fs", "vs"), 1e-6, off)
    assert abs(alone.best["sigma1"] / NARROW["sigma1"] - 1.0) > 0.3


#: a plant like the sweep's 2038: 10.4 kg on stiff bristles (sigma0
#: 1.07e6 N/m, a damping ratio of 0.52), a narrow dip (v_s 0.11 mm/s), k_ba
#: 0.455
STIFF = {"m": 10.4, "sigma0": 1.07e6, "sigma1": 3447.0, "sigma2": 23.3, "fc": 184.6,
         "fs": 339.0, "vs": 1.09e-4, "kba": 0.455}


def test_the_joint_fit_finds_sigma1_from_a_damping_ratio_when_the_first_fit_is_far_off(
        monkeypatch):
    """A start whose sigma1 is a sixteenth of the plant's (a damping ratio
    of 0.03; the sweep's plant 2038 had its first fit's so): from it alone
    the joint fit settles in another valley (k_ba near 0, v_s several
    times the plant's), as 2038's did; with the starts on the grid of
    damping ratios (JOINT_SIGMA1_ZETAS, each with a grid of its own) it
    finds the plant."""
    monkeypatch.setattr(ident_oe, "JOINT_SIGMA1_STARTS", (1.0,))
    ramps, segs, fixed, start, bk = joint_setup(11, STIFF)
    off = dict(start, **bk.best, sigma1=STIFF["sigma1"] / 16.0)
    joint = ident_oe.fit_joint(dict(fixed, **bk.best), segs, ramps, ("fs", "vs"), 1e-6, off)
    assert joint.best["sigma1"] == pytest.approx(STIFF["sigma1"], rel=0.05)
    assert joint.best["fs"] == pytest.approx(STIFF["fs"], rel=0.02)
    assert joint.best["vs"] == pytest.approx(STIFF["vs"], rel=0.1)
    assert abs(joint.best["kba"] - STIFF["kba"]) < 0.02
    alone = ident_oe.fit_joint(dict(fixed, **bk.best), segs, ramps, ("fs", "vs"), 1e-6, off,
                               zetas=())
    assert abs(alone.best["kba"] - STIFF["kba"]) > 0.2
    assert alone.best["vs"] > 2.0 * STIFF["vs"]


def test_the_sigma1_starts_are_the_multiples_then_the_damping_ratios_apart_from_them():
    """The joint fit's sigma1 starts: the first fit's times
    JOINT_SIGMA1_STARTS (descending from the first one's grid cells), then
    sigma1 = 2 zeta sqrt(sigma0 m) for each zeta of JOINT_SIGMA1_ZETAS
    (each with a grid of its own) but those within JOINT_SIGMA1_APART of
    a start before them."""
    fixed = {"m": 10.0}
    start = {"sigma0": 1e5, "sigma1": 2.0 * 0.5 * math.sqrt(1e5 * 10.0)}
    got = ident_oe.sigma1_starts(start, fixed)
    n = len(ident_oe.JOINT_SIGMA1_STARTS)
    assert [s for s, _ in got[:n]] == pytest.approx(
        [start["sigma1"] * f for f in ident_oe.JOINT_SIGMA1_STARTS])
    assert [own for _, own in got] == [False] * n + [True] * (len(got) - n)
    crit = 2.0 * math.sqrt(1e5 * 10.0)
    zetas = [s / crit for s, _ in got[n:]]
    for z in ident_oe.JOINT_SIGMA1_ZETAS:
        near = min(abs(math.log(z * crit / s)) for s, _ in got)
        assert any(math.isclose(z, q) for q in zetas) or (
            near <= math.log(ident_oe.JOINT_SIGMA1_APART))
    for i, (s, _) in enumerate(got):
        assert all(abs(math.log(s / t)) > math.log(ident_oe.JOINT_SIGMA1_APART)
                   for t, _ in got[:i])
    # zeta 0.5 is the start's own: not again; 0.1 lies 1.65x below the least
    # multiple (0.165)
    assert not any(math.isclose(0.5, q) for q in zetas)
    assert any(math.isclose(0.1, q) for q in zetas)


def test_the_joint_fit_finds_f_m_from_a_break_away_fit_stuck_in_a_corner():
    """The break-away fit can end in a corner of its cost (f_M at its bound
    of f_m + 1e7 N, v_s at 1e-7 m/s: a bump no onset sees).  No multiple of
    that f_M reaches the onsets; the joint fit's grid also holds multiples
    of the largest onset force, and from there finds f_M, v_s and k_ba."""
    ramps, segs, fixed, start, bk = joint_setup(11)
    corner = {"fs": fixed["fc"] + 1e7, "vs": 1e-7, "kba": bk.best["kba"]}
    joint = ident_oe.fit_joint(dict(fixed, **corner), segs, ramps, ("fs", "vs"), 1e-6,
                               dict(start, **corner))
    assert joint.value["fs"] == pytest.approx(NARROW["fs"], rel=0.02)
    assert joint.value["vs"] == pytest.approx(NARROW["vs"], rel=0.05)
    assert abs(joint.value["kba"] - NARROW["kba"]) < 0.01


def test_each_k_ba_of_the_grid_descends_and_the_lowest_cost_wins(monkeypatch):
    """The grid's cost is a poor guide across k_ba: on these ramps, with
    the grid's k_ba at 0.3 and 0.7, the best cell is 0.7's, whose descent
    ends in another valley (f_M near 130 N, v_s under 1e-4 m/s); 0.3's
    cell fits worse but descends to the plant.  Each k_ba's best cell
    descends, and the lowest cost wins."""
    monkeypatch.setattr(ident_oe, "JOINT_GRID_KBA", (0.3, 0.7))
    ramps, segs, fixed, start, bk = joint_setup(13)
    joint = ident_oe.fit_joint(dict(fixed, **bk.best), segs, ramps, ("fs", "vs"), 1e-6,
                               dict(start, **bk.best))
    assert abs(joint.best["kba"] - NARROW["kba"]) < 0.01
    assert joint.best["fs"] == pytest.approx(NARROW["fs"], rel=0.02)
    assert joint.best["vs"] == pytest.approx(NARROW["vs"], rel=0.05)
    assert joint.best["sigma1"] == pytest.approx(NARROW["sigma1"], rel=0.05)


def test_the_joint_fit_stops_at_its_work_budget_and_says_so():
    """The joint fit counts the model's RK4 steps (work_steps: the same on
    any machine) and stops past its budget where it is, with a note: the
    same fit with the budget set to a tenth of what it needs runs well under
    half of it, from one sigma1 start, and says so; with the default budget
    it converges, without the note."""
    ramps, segs, fixed, start, bk = joint_setup(11)
    begin = dict(start, **bk.best)
    w0 = ident_oe.work_steps()
    full = ident_oe.fit_joint(dict(fixed, **bk.best), segs, ramps, ("fs", "vs"), 1e-6, begin)
    needed = ident_oe.work_steps() - w0
    assert 0 < needed < ident_oe.JOINT_WORK_MAX_STEPS
    assert not any("work budget" in n for n in full.notes)
    assert full.best["sigma1"] == pytest.approx(NARROW["sigma1"], rel=0.05)
    w0 = ident_oe.work_steps()
    cut = ident_oe.fit_joint(dict(fixed, **bk.best), segs, ramps, ("fs", "vs"), 1e-6, begin,
                             work_max_steps=0.1 * needed)
    used = ident_oe.work_steps() - w0
    assert used < 0.5 * needed
    (note,) = [n for n in cut.notes if "work budget" in n]
    n_starts = len(ident_oe.sigma1_starts(begin, fixed))
    assert n_starts > len(ident_oe.JOINT_SIGMA1_STARTS)
    assert f"1 of {n_starts} sigma1 starts" in note and "not a converged fit" in note
    assert all(math.isfinite(v) for v in cut.best.values())


def test_onsets_that_cannot_tell_f_m_leave_it_unidentified():
    """A plant whose every ramp is fast against sigma0 v_s breaks away near
    f_m whatever f_M is: the profile of the onsets widens f_M's interval
    past the limit, and the fit does not report a value."""
    soft = dict(NARROW, sigma0=7.5e3, sigma1=2.0 * 0.5 * math.sqrt(7.5e3 * 10.0), vs=1e-4)
    rng = np.random.default_rng(5)
    ramps, _ = plan_ramps(soft, rng)
    fixed = {k: soft[k] for k in ("m", "sigma0", "sigma1", "sigma2", "fc")}
    bk = ident_oe.fit_breakaway(fixed, ramps)
    ci, notes = ident_oe.profile_widen(fixed, ramps, bk.best,
                                       {k: (0.99 * bk.best[k], 1.01 * bk.best[k])
                                        for k in ("fs", "vs")})
    assert bk.value["fs"] is None or ci["fs"][1] / ci["fs"][0] > ident_oe.BK_CI_OPEN["fs"]
    assert ci["fs"][1] / ci["fs"][0] > 1.5 and any(n.startswith("fs") for n in notes)


def test_trim_sliding_cuts_a_segment_where_the_axis_slides():
    u = np.linspace(0.0, 60.0, 400)
    x = u / 7.5e4
    x[300:] += np.arange(100) * 2e-4               # sliding from sample 300
    (s,) = ident_oe.trim_sliding([ident_oe.Segment(u, x, BK_DT)], 7.5e4)
    assert 300 < s.u.size <= 312
    assert ident_oe.trim_sliding([ident_oe.Segment(u[:40], x[:40], BK_DT)], 7.5e4) == []


def test_substeps_follow_the_stiffness_and_a_divergence_is_reported():
    assert ident_oe.substeps_for(TRUE, 1e-3) == ident_oe.SUBSTEPS
    stiff = dict(TRUE, sigma0=1e9, m=0.5)
    n = ident_oe.substeps_for(stiff, 5e-3)
    k = n // ident_oe.SUBSTEPS
    assert n > ident_oe.SUBSTEPS and n % ident_oe.SUBSTEPS == 0 and k & (k - 1) == 0
    assert n <= ident_oe.SIM_SUBSTEPS_MAX
    # sliding hard at a step the RK4 cannot follow: diverges, and says so
    u = np.concatenate([[0.0], np.full(400, 50.0)])
    slide = dict(TRUE, sigma0=1e6, sigma1=1.0, m=0.5, fc=1.0, fs=1.2)
    with pytest.raises(BadInput, match="diverged"):
        ident_oe.simulate(slide, u, 5e-3)
    x, _ = ident_oe.simulate(slide, u, 5e-3, check=False)
    assert not np.all(np.isfinite(x))
