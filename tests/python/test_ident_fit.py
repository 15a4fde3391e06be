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

from epac_tools import ident, ident_fit, ident_oe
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


#: the steady holds of a live run of the sweep's plant 2036 (44 kg, f_m
#: 8.48 N, f_M 22.3 N, v_s 0.35 mm/s, sigma2 1.9 N s/m): velocity [m/s],
#: mean force [N], its standard error [N].  The slowest two hold 6.9 and
#: 7.2 N, below f_m (the heavy axis sticks and slips at 1-2 mm/s)
HOLDS_2036 = [
    (-0.001039, -6.85, 0.4526), (0.001862, 7.2029, 0.4598), (0.003344, 8.0075, 0.1996),
    (-0.003304, -8.1285, 0.6334), (0.006204, 8.364, 0.2819), (-0.006278, -8.0323, 0.2499),
    (0.011382, 8.4403, 0.2619), (-0.011365, -8.5174, 0.4663), (0.020823, 8.7773, 0.2574),
    (-0.020831, -8.7102, 0.2964), (0.038215, 9.0382, 0.3379), (-0.038202, -9.1445, 0.4548),
    (0.070257, 9.1728, 0.1918), (-0.070307, -8.9013, 0.2808), (0.129321, 8.2839, 0.4384),
    (-0.129114, -9.2118, 0.2286), (-0.100041, -8.4698, 0.2798)]


def test_a_whole_map_without_friction_gives_way_to_the_map_beyond_the_dip():
    """On those holds the whole map (eq. (23)) reads the low slow holds as a
    dip upside down: f_m < 0 with a v_s beyond the holds and sigma2 91 N s/m,
    which the plant model of the output-error fit refuses.  The map beyond
    the dip takes its place,
    with f_m within 5 % of the plant's, and a note that says why."""
    used = [ident_fit.Hold(vd=v, v=v, f=f, f_se=se, f_sd=se, t0=0.0, t1=1.0)
            for v, f, se in HOLDS_2036]
    whole = ident_fit.fit_holds(used)
    assert whole.value["fc"] < 0.0
    fit, note = ident_fit.beyond_dip_if_no_friction(used, whole)
    assert fit.value["fc"] == pytest.approx(8.475, rel=0.05)
    assert fit.value["fs"] == fit.value["fc"]         # the dip left to the ramps
    assert "no friction at f_m <= 0" in note and "beyond the dip" in note
    # the plant's own map at the same speeds and errors: kept as it is
    model = [ident_fit.Hold(vd=v, v=v, f=math.copysign(8.475 + 13.79 * math.exp(
        -(v / 3.504e-4) ** 2), v) + 1.917 * v, f_se=se, f_sd=se, t0=0.0, t1=1.0)
        for v, _, se in HOLDS_2036]
    whole = ident_fit.fit_holds(model)
    kept, none = ident_fit.beyond_dip_if_no_friction(model, whole)
    assert none == "" and kept is whole
    assert kept.value["fc"] == pytest.approx(8.475, rel=0.01)


def test_a_log_without_telemetry_is_an_error(tmp_path):
    log = tmp_path / "other.log"
    log.write_text("(1.000000) can0 123#0011223344556677\n(1.001000) can0 7FF#00\n")
    with pytest.raises(BadInput, match="no epac telemetry"):
        ident_fit.fit_log(log, load_dbc())
    assert ident.run(["fit", str(log), "-o", str(tmp_path / "o")]) == 2
    assert not (tmp_path / "o" / "ident.json").exists()


def test_the_drive_clock_comes_from_the_telemetry_seq():
    """A log stamped by a host while the drive ran 10 times faster than its
    wall clock, with the bus's jitter and frames of one read sharing a
    stamp: every sample's time on the drive's clock is k periods after the
    first (the period from the ParamResponses of telemetry_hz and dt),
    TelemetryB frames go with their own sample by Seq, and the rate comes
    out 10."""
    rng = np.random.default_rng(5)
    n, period = 3000, 5e-3
    drive_t = np.arange(n) * period
    wall = drive_t / 10.0 + rng.uniform(0.0, 2e-4, n)
    wall = np.maximum.accumulate(np.floor(wall / 4e-4) * 4e-4)   # batched stamps
    seq = np.arange(n) % 256
    s = {"tA": wall, "v": np.zeros(n), "vd": np.zeros(n), "seqA": seq.astype(float),
         "tB": wall + 1e-5, "u": np.zeros(n), "seqB": seq.astype(float),
         "tD": np.zeros(0), "pos": np.zeros(0), "tF": wall[::7] + 2e-5,
         "force": np.zeros(len(wall[::7])), "states": [], "t_last": float(wall[-1]),
         "params": [(0.0, 15, 1e-3), (0.0, 33, 200.0)]}
    periods = ident_fit.sample_period_s(s, 33, 15)
    assert periods == [(0.0, pytest.approx(period))]
    out, rate = ident_fit.to_drive_clock(s, periods)
    assert rate == pytest.approx(10.0, rel=0.01)
    assert np.allclose(out["tA"] - out["tA"][0], drive_t, atol=1e-9)
    assert np.allclose(out["tB"] - out["tA"][0], drive_t, atol=1e-9)
    # the master's frames land between the samples they came between
    assert np.all(np.diff(out["tF"]) >= 0)
    assert np.max(np.abs((out["tF"] - out["tA"][0]) - drive_t[::7])) < 3 * period
    # without the ParamResponses the log's own stamps stand
    same, rate1 = ident_fit.to_drive_clock(s, [])
    assert same is s and rate1 == 1.0


def drive_slew(frames_t, frames_f, frames_r, n_ticks, tick):
    """The force of each tick as the drive takes SetForce frames (the force
    mode's law, epac_app.h): from the first tick at or after a frame, the
    set-point in use moves toward its force by at most its rate a tick (0:
    at once)."""
    u = np.zeros(n_ticks)
    first = np.ceil(np.asarray(frames_t) / tick - 1e-9).astype(int)
    f = 0.0
    for i in range(n_ticks):
        j = int(np.searchsorted(first, i, side="right")) - 1
        if j >= 0:
            target, rate = frames_f[j], frames_r[j]
            step = rate * tick
            f = target if rate == 0.0 else (min(f + step, target) if target >= f
                                            else max(f - step, target))
        u[i] = f
    return u


def test_a_ramp_the_drive_runs_is_rebuilt_at_every_tick():
    """Protocol 7's frames carry the rate the drive ramps its force set-point
    at, toward the frame's force: a master asking for a ramp to 60 N at
    200 N/s (frames ten ticks apart, some 3.3 ticks late), down to 20 N at
    500 N/s, then 0 N at once (the drop at an onset), each sample five
    ticks apart: the forces are rebuilt tick for tick, the ramp's start and
    its landing inside a bracket included; the same samples read as a
    staircase (no rates) are off by up to a sample's rise."""
    tick, every = 1e-3, 5
    n_ticks = 600
    late = 3.3e-3 * (np.arange(60) % 3 == 1)
    frames_t = 0.0123 + np.arange(0, 600, 10)[:60] * tick + late
    frames_f = np.where(frames_t < 0.4, 60.0, np.where(frames_t < 0.5431, 20.0, 0.0))
    frames_r = np.where(frames_t < 0.4, 200.0, np.where(frames_t < 0.5431, 500.0, 0.0))
    frames_t = np.concatenate([[0.0071], frames_t])
    frames_f = np.concatenate([[0.0], frames_f])
    frames_r = np.concatenate([[0.0], frames_r])
    truth = drive_slew(frames_t, frames_f, frames_r, n_ticks, tick)
    assert truth.max() == pytest.approx(60.0) and truth[-1] == 0.0
    tb = np.arange(0, n_ticks, every) * tick
    ub = truth[::every]
    u = ident_fit.tick_forces(tb, ub, every, frames_t, frames_f, tick, frames_r)
    assert u.size == (tb.size - 1) * every + 1
    assert np.array_equal(u[::every], ub)
    err = np.abs(u - truth[:u.size])
    assert np.max(err) < 1e-9, (np.max(err), int(np.argmax(err)))
    stair = ident_fit.tick_forces(tb, ub, every, frames_t, frames_f, tick)
    assert np.max(np.abs(stair - truth[:stair.size])) > 2 * 200.0 * tick


def test_force_windows_end_where_the_force_is_back_at_0_at_once():
    """A force window runs from the last 0 N frame before the force leaves
    0 to the frame that brings it back at once: a frame asking for 0 N at a
    rate (a ramp down the drive runs) stays inside it; a frame gap starts a
    new one; without rates (protocol 6) every 0 N frame ends one."""
    t = np.arange(12) * 0.01
    f = np.array([0.0, 0.0, 50.0, 50.0, 0.0, 0.0, 0.0, 0.0, 30.0, 30.0, 0.0, 0.0])
    r = np.array([0.0, 0.0, 100.0, 100.0, 100.0, 100.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    assert ident_fit.force_windows(t, f, r) == [(t[1], t[5]), (t[7], t[9])]
    assert ident_fit.force_windows(t, f) == [(t[1], t[3]), (t[7], t[9])]
    gap = t.copy()
    gap[8:] += 1.0
    assert ident_fit.force_windows(gap, f, r) == [(t[1], t[5]), (gap[8], gap[9])]


def test_the_force_of_every_tick_is_rebuilt_from_the_samples_and_the_frames():
    """The force mode holds each set-point until the next (a staircase whose
    steps fall between the telemetry's samples, five ticks apart): each
    step is put at the first tick after its frame (within the samples'
    bracket); a step whose frame the log lacks at the bracket's middle; and
    a pre-sliding segment of such a log simulates the forces of the ticks
    (Segment.every) from the last sample before the window, at rest."""
    tick, every = 1e-3, 5
    n_ticks = 400
    frames_t = 0.0004 + np.arange(0, n_ticks, 10) * tick + 3.3e-3   # a step every 10 ticks
    frames_f = 0.5 * np.arange(1, frames_t.size + 1)
    truth = np.zeros(n_ticks)
    for t_f, f in zip(frames_t, frames_f):
        truth[int(math.ceil(t_f / tick - 1e-6)):] = f
    tb = np.arange(0, n_ticks, every) * tick
    ub = truth[::every]
    u = ident_fit.tick_forces(tb, ub, every, frames_t, frames_f, tick)
    assert u.size == (tb.size - 1) * every + 1
    assert np.array_equal(u, truth[:u.size])
    # without the frames each step sits in its bracket's middle: a tick
    # or two off, never outside the samples' values
    mid = ident_fit.tick_forces(tb, ub, every, np.zeros(0), np.zeros(0), tick)
    assert np.array_equal(mid[::every], ub) and not np.array_equal(mid, truth[:mid.size])
    steps = np.flatnonzero(np.diff(mid)) - np.flatnonzero(np.diff(truth[:mid.size]))
    assert np.max(np.abs(steps)) <= 2
    # a window of that log: a segment at the ticks, its positions at the samples
    s = {"tB": tb, "u": ub, "tD": tb, "pos": 1e-6 * np.arange(tb.size, dtype=float),
         "tF": frames_t, "force": frames_f}
    (seg,) = ident_fit.presliding_segments(s, [(frames_t[0] - 1e-4, tb[-1])], every * tick, tick)
    assert seg.every == every and seg.dt == tick and seg.x.size == tb.size
    assert seg.u_samples[0] == 0.0 and np.array_equal(seg.u_samples, ub)
    # a telemetry rate that is not a whole number of ticks: the samples' grid
    (coarse,) = ident_fit.presliding_segments(s, [(frames_t[0] - 1e-4, tb[-1])],
                                              every * tick, 0.0013)
    assert coarse.every == 1 and coarse.dt == every * tick
    # a gap in the telemetry (a sample lost on the bus) inside the window:
    # the ticks between the samples either side are unknown, so the window
    # goes back to the samples' grid from its start, its forces the
    # samples' interpolated (window_forces)
    keep = np.ones(tb.size, dtype=bool)
    keep[40] = False
    gap = {k: (v[keep] if k in ("tB", "u", "tD", "pos") else v) for k, v in s.items()}
    t0, t1 = frames_t[0] - 1e-4, tb[-1]
    u_gap, step, per, ib = ident_fit.window_forces(gap, t0, t1, every * tick, tick)
    assert step == every * tick and per == 1 and ib is None
    grid = np.arange(t0, t1, every * tick)
    assert np.array_equal(u_gap, np.interp(grid, gap["tB"], gap["u"]))
    (lost,) = ident_fit.presliding_segments(gap, [(t0, t1)], every * tick, tick)
    assert lost.every == 1 and lost.dt == every * tick and lost.x.size == grid.size
    # the same window without the gap is at the ticks
    u_ok, step_ok, per_ok, ib_ok = ident_fit.window_forces(s, t0, t1, every * tick, tick)
    assert step_ok == tick and per_ok == every and ib_ok is not None


def test_a_stiff_plant_slides_at_its_onset_when_the_ramp_is_simulated_at_the_ticks():
    """Plant 2030 of the sweep (3.1 kg, sigma0 1.56e6 N/m, k_ba f_M above
    f_m) under the plan's 4 s break-away ramp, set-points at 100 Hz held
    over 1 ms ticks, seen every 5 ticks: the ramp as the fit builds it
    from such a log, one force a tick, makes the plant's own model slide
    at the measured onset (within two standard errors of it); the same forces
    held over the samples' 5 ms (the log without its tick) make it slide
    some 50 N late, dozens of the onset's standard errors."""
    plant = {"m": 3.1, "sigma0": 1.56e6, "sigma1": 1394.0, "sigma2": 0.26, "fc": 71.6,
             "fs": 253.6, "vs": 5.6e-4, "kba": 0.328}
    tick, every = 1e-3, 5
    seg = ident.Segment("breakaway", "force", ident.BREAKAWAY_CAP_FC, 4.0, 0.0, 0.0)
    frames_f = ident.force_profile(seg, plant["fc"], 100.0)
    frames_t = 0.0037 + np.arange(frames_f.size) * 0.01
    u = np.zeros(frames_f.size * 10 + 10)
    for t_f, f in zip(frames_t, frames_f):
        u[int(math.ceil(t_f / tick - 1e-6)):] = f
    # past the onset the plant slides off: its RK4 diverges, which is sliding
    x, v = ident_oe.simulate(plant, u, tick, check=False)
    v, x = np.nan_to_num(v, nan=1.0), np.nan_to_num(x, nan=1.0)
    tb = np.arange(0, u.size, every) * tick
    vb, ub = v[:-1][::every], u[::every]
    k_on = int(np.flatnonzero(np.abs(vb) > ident_fit.ONSET_V)[0])
    s = {"tB": tb, "u": ub, "tA": tb, "v": vb, "tD": tb, "pos": x[:-1][::every],
         "tF": frames_t, "force": frames_f}
    bk = ident_fit.Breakaway(float(frames_t[0] - 1e-4), float(tb[k_on]), float(ub[k_on]), 0.0)
    window = [(bk.t0, float(tb[-1]))]
    (at_ticks,) = ident_fit.breakaway_ramps(s, window, [bk], plant["fc"], every * tick, tick)
    assert at_ticks.dt == tick and at_ticks.f_on == pytest.approx(ub[k_on])
    # within two of the onset's standard errors: the frames' steps are 0.9 N,
    # the samples see the onset up to a sample late
    assert abs(ident_oe.ramp_onset_n(plant, at_ticks) - at_ticks.f_on) < 2.0 * at_ticks.sigma_n
    (held,) = ident_fit.breakaway_ramps(s, window, [bk], plant["fc"], every * tick, None)
    assert held.dt == every * tick and held.sigma_n == pytest.approx(at_ticks.sigma_n, rel=0.01)
    assert ident_oe.ramp_onset_n(plant, held) - held.f_on > 20.0 * held.sigma_n


def test_the_probe_weighs_the_axis_whatever_the_loop(tmp_path):
    """The mass probe of the plan on a SIL plant of 3 kg, in the PI mode with
    the model mass at the right value and at a third of it (a sluggish
    loop): the integral regression gives the mass within 5 % both times."""
    lim = ident.PlanLimits(-0.25, 0.25, 500.0, 1.0)
    seg = ident.probe_segment(0.0, lim)
    rest = ident.Segment("move", "pi", 0.0, 0.3, 0.0, 0.0)
    t, vd, acc = ident.profile([rest, seg, rest], lim, 1000.0)
    path = tmp_path / "probe.csv"
    np.savetxt(path, np.column_stack([t, vd, acc]), delimiter=",", header="t,vd,vd_dot",
               comments="", fmt="%.9g")
    for m_model in (3.0, 1.0):
        out = tmp_path / f"m{m_model:g}"
        args = [str(SIL), "--paper", "--scenario", f"file:{path}", "--duration",
                f"{t[-1]:.6f}", "--mode", "pi", "--set", f"m={m_model:g}", "--set",
                "gamma=1e-3", "--set", "sensor.noise=1e-3", "--set", "sensor.res=1e-6",
                "--set", "plant.m=3", "--set", "plant.fc=30", "--set", "plant.fs=60",
                "--set", "plant.vs=2e-3", "--set", "plant.sigma0=1e5",
                "--set", "plant.sigma1=550", "--out", str(out)]
        subprocess.run(args, check=True, capture_output=True, timeout=120)
        d = np.genfromtxt(out / "trace.csv", delimiter=",", names=True)
        s = {"tA": d["t"], "v": d["v"], "tB": d["t"], "u": d["u"]}
        fit = ident_fit.probe_mass(s, 0.3, float(t[-1]), seg.value)
        assert fit.m == pytest.approx(3.0, rel=0.05), (m_model, fit)
        assert fit.friction_n == pytest.approx(30.0, rel=0.1)
    # a probe the axis did not slide in gives no mass, and says why
    still = {"tA": d["t"], "v": np.zeros(d["t"].size), "tB": d["t"], "u": d["u"]}
    fit = ident_fit.probe_mass(still, 0.3, float(t[-1]), seg.value)
    assert math.isnan(fit.m) and "no motion" in fit.why


def test_a_breakaway_is_found_at_the_onset_of_sliding():
    """A force ramp at 20 N/s whose axis creeps, then slides at 40 N: the
    break-away's force is the ramp's at the first speed above ONSET_V."""
    t = np.arange(4000) * 1e-3
    f = 20.0 * t
    v = np.where(f < 40.0, 1e-4, 0.5 * (f - 40.0) + 1e-4)
    s = {"tA": t, "v": v, "tB": t, "u": f, "tF": t[::10], "force": f[::10]}
    (bk,) = ident_fit.find_breakaways(s, [(0.0, 3.999)])
    # v = 0.5 (f - 40) passes ONSET_V at f = 40 + ONSET_V / 0.5, to a sample
    assert bk.force_n == pytest.approx(40.0 + ident_fit.ONSET_V / 0.5, abs=0.03)
    assert bk.rate_n_per_s == pytest.approx(20.0, rel=1e-6)
    # a ramp that never slides is no break-away
    assert ident_fit.find_breakaways(dict(s, v=np.full(t.size, 1e-4)), [(0.0, 3.999)]) == []


def test_a_truncated_log_is_an_error_and_leaves_no_ident_json(scenario, tmp_path):
    """The log of a run cut short mid-line (a recorder killed): what it
    holds is read, a clear error says what is missing, and no ident.json is
    written."""
    plant = {"m": 10.0, "fc": 50.0, "fs": 75.0, "vs": 5e-3, "sigma2": 0.4,
             "sigma0": 1e5, "sigma1": 300.0}
    log = sil_run(scenario, plant, tmp_path / "run")
    text = log.read_bytes()
    cut = tmp_path / "cut.log"
    cut.write_bytes(text[: len(text) // 8 + 17])      # mid-line, early in the holds
    out = tmp_path / "fit"
    assert ident.run(["fit", str(cut), "-o", str(out)]) == 2
    assert not (out / "ident.json").exists()
    with pytest.raises(BadInput, match="steady holds"):
        ident_fit.fit_log(cut, load_dbc())
