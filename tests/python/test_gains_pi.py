"""Tests of epac-gains pi, the PI velocity-loop designer (mode 4, pi).

Every figure the tool gives is checked against this file's own evaluation
of the loop, written independently of epac_tools.design:

  L(jw) = (k + k_i/(jw)) / (jw) * exp(-jw T_d) / (1 + jw tau),
  T_d = dt (velocity the mean over the period) or dt/2 (a sample),

its crossover |L| = 1 found by bisection on |L(jw)| (it falls monotonically),
its phase unwrapped on a dense grid from -180 deg at w -> 0 and then
continued exactly (arg of L(jw) / L(jw_grid)), the phase crossover found by
bisection the same way. No expected figure is copied from the tool's output.
"""

import math
import pathlib
import re
import subprocess
import sys

import numpy as np
import pytest

from epac_tools import design, fwcheck, gains, gains_pi, model

ROOT = pathlib.Path(__file__).resolve().parents[2]
DEFAULTS_H = ROOT / "firmware" / "include" / "epac" / "epac_defaults.h"
CONFIG_H = ROOT / "firmware" / "include" / "epac" / "epac_config.h"
TOOLS_DIR = ROOT / "tools"

#: How close the design must put the loop to what was asked, measured here.
PM_TOL_DEG = 1e-6          # the rule is exact: only rounding and bisection
W_TOL_REL = 1e-9
#: How close the tool's own grid measurement must be to this file's.
TOOL_PM_TOL_DEG = 1e-4     # linear interpolation on 4000 points a decade
TOOL_W_TOL_REL = 1e-6
TOOL_GM_TOL_REL = 1e-6
#: The report prints PM with 4 decimals, the rest with 6 significant digits.
PRINTED_PM_TOL_DEG = 6e-5
PRINTED_REL = 6e-6


# ---- the independent evaluation ------------------------------------------------

def loop(k, ki, td, tau, w):
    s = 1j * np.asarray(w, dtype=float)
    return (k + ki / s) / s * np.exp(-s * td) / (1.0 + s * tau)


def bisect(f, lo, hi, steps=200):
    """A root of f in [lo, hi] (f(lo) >= 0 >= f(hi)), bisected in log w."""
    assert f(lo) >= 0.0 >= f(hi)
    for _ in range(steps):
        mid = math.sqrt(lo * hi)
        if f(mid) > 0.0:
            lo = mid
        else:
            hi = mid
    return math.sqrt(lo * hi)


def margins(k, ki, td, tau):
    """(w_c, PM [deg], w_180, GM) of the loop, measured here."""
    # arg L <= -90 deg - w T_d reaches -180 deg by w = pi/(2 T_d): the grid
    # ends a little above that, fine enough for np.unwrap all the way
    w = np.logspace(-4, math.log10(10.0 / td), 100001)
    big_l = loop(k, ki, td, tau, w)
    mag = np.abs(big_l)
    phase = np.unwrap(np.angle(big_l))
    # a double integrator at low frequency: arg L -> -pi
    phase -= 2.0 * math.pi * round((phase[0] + math.pi) / (2.0 * math.pi))
    assert abs(phase[0] + math.pi) < 0.1
    assert np.all(np.abs(np.diff(phase)) < 0.1)        # the grid is fine enough

    def phase_at(x, i):
        """arg L(jx), continued from grid point i (x near w[i])."""
        ratio = complex(loop(k, ki, td, tau, x) / big_l[i])
        return phase[i] + math.atan2(ratio.imag, ratio.real)

    i = int(np.nonzero((mag[:-1] >= 1.0) & (mag[1:] < 1.0))[0][0])
    w_c = bisect(lambda x: abs(complex(loop(k, ki, td, tau, x))) - 1.0, w[i], w[i + 1])
    pm = math.degrees(math.pi + phase_at(w_c, i))
    above = phase + math.pi
    cross = np.nonzero((above[:-1] > 0.0) & (above[1:] <= 0.0) & (w[1:] > w_c))[0]
    if cross.size == 0:
        return w_c, pm, math.inf, math.inf
    j = int(cross[0])
    w_180 = bisect(lambda x: math.pi + phase_at(x, j), w[j], w[j + 1])
    gm = 1.0 / abs(complex(loop(k, ki, td, tau, w_180)))
    return w_c, pm, w_180, gm


def header_define(path, name):
    for line in path.read_text(encoding="utf-8").splitlines():
        m = re.match(rf"\s*#\s*define\s+{name}\s+(\S+)", line)
        if m:
            return float(m.group(1))
    raise AssertionError(f"{name} not in {path}")


def run_cli(argv, capsys):
    status = gains.run(["pi", *argv])
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def report_figures(text):
    """The figures of the report's lines."""
    def grab(pattern):
        m = re.search(pattern, text, re.MULTILINE)
        assert m, (pattern, text)
        return float(m.group(1))
    return {
        "k": grab(r"^  k   = (\S+) +1/s "),
        "ki": grab(r"^  k_i = (\S+) +1/s\^2 "),
        "w_c": grab(r"^  crossover +w_c += (\S+) rad/s"),
        "pm": grab(r"^  phase margin +PM += (\S+) deg"),
        "w_180": grab(r"^  phase crossover +w_180 = (\S+) rad/s"),
        "gm": grab(r"^  gain margin +GM += (\S+) \("),
    }


def emitted(argv, capsys):
    """k and ki from --emit (master format), full precision."""
    status, out, _ = run_cli([*argv, "--emit", "-q"], capsys)
    assert status == 0
    lines = out.splitlines()
    assert [ln.split()[:2] for ln in lines] == [["param-write", "k"],
                                                ["param-write", "ki"]]
    return float(lines[0].split()[2]), float(lines[1].split()[2])


# ---- the design hits what was asked ------------------------------------------------

CASES = [   # (w_c rad/s, PM deg, dt s, tau s, velocity)
    (126.0, 45.0, 1e-3, 0.0, "mean"),
    (300.0, 45.0, 1e-3, 0.0, "sample"),
    (100.0, 60.0, 1e-3, 2e-3, "mean"),
    (50.0, 30.0, 5e-3, 0.0, "mean"),
    (1500.0, 20.0, 1e-4, 1e-4, "sample"),
]


@pytest.mark.parametrize("w_c, pm, dt, tau, velocity", CASES)
def test_bandwidth_design_meets_pm_and_crossover(w_c, pm, dt, tau, velocity):
    td = dt if velocity == "mean" else dt / 2.0
    d = design.pi_design_bandwidth(w_c, pm, design.pi_delay(dt, velocity), tau)
    assert d.td == td and d.k > 0.0 and d.ki > 0.0
    got_w, got_pm, got_w180, got_gm = margins(d.k, d.ki, td, tau)
    assert got_w == pytest.approx(w_c, rel=W_TOL_REL)
    assert got_pm == pytest.approx(pm, abs=PM_TOL_DEG)
    assert got_w180 > got_w and got_gm > 1.0
    # the tool's own grid measurement agrees with this one
    m = design.pi_margins(d.k, d.ki, d.td, d.tau)
    assert m.omega_c == pytest.approx(got_w, rel=TOOL_W_TOL_REL)
    assert m.pm_deg == pytest.approx(got_pm, abs=TOOL_PM_TOL_DEG)
    assert m.omega_180 == pytest.approx(got_w180, rel=TOOL_W_TOL_REL)
    assert m.gm == pytest.approx(got_gm, rel=TOOL_GM_TOL_REL)
    assert m.gm_db == pytest.approx(20.0 * math.log10(got_gm), abs=1e-4)


@pytest.mark.parametrize("k, pm, dt, tau, velocity", [
    (100.0, 45.0, 1e-3, 0.0, "mean"),
    (100.0, 45.0, 1e-3, 0.0, "sample"),
    (40.0, 60.0, 1e-3, 5e-3, "mean"),
    (500.0, 30.0, 1e-3, 0.0, "sample"),
])
def test_gain_design_meets_pm_at_the_given_k(k, pm, dt, tau, velocity):
    d = design.pi_design_gain(k, pm, design.pi_delay(dt, velocity), tau)
    assert d.k == k and d.ki > 0.0
    got_w, got_pm, _, _ = margins(d.k, d.ki, d.td, tau)
    assert got_pm == pytest.approx(pm, abs=PM_TOL_DEG)
    assert d.omega_c == pytest.approx(got_w, rel=W_TOL_REL)


@pytest.mark.parametrize("w_c, pm, dt, tau, velocity", CASES[:4])
def test_cli_report_matches_the_independent_margins(w_c, pm, dt, tau, velocity, capsys):
    argv = ["--bandwidth", str(w_c), "--pm", str(pm), "--dt", str(dt),
            "--tau", str(tau), "--velocity", velocity]
    status, out, err = run_cli(argv, capsys)
    assert status == 0, err
    printed = report_figures(out)
    k, ki = emitted(argv, capsys)
    td = dt if velocity == "mean" else dt / 2.0
    got_w, got_pm, got_w180, got_gm = margins(k, ki, td, tau)
    assert got_w == pytest.approx(w_c, rel=1e-9)
    assert got_pm == pytest.approx(pm, abs=1e-6)
    assert printed["k"] == pytest.approx(k, rel=PRINTED_REL)
    assert printed["ki"] == pytest.approx(ki, rel=PRINTED_REL)
    assert printed["w_c"] == pytest.approx(got_w, rel=PRINTED_REL)
    assert printed["pm"] == pytest.approx(got_pm, abs=PRINTED_PM_TOL_DEG + TOOL_PM_TOL_DEG)
    assert printed["w_180"] == pytest.approx(got_w180, rel=PRINTED_REL)
    assert printed["gm"] == pytest.approx(got_gm, rel=PRINTED_REL)
    assert "verdict: PASS" in out


@pytest.mark.parametrize("k, td", [(100.0, 1e-3), (0.2, 1e-3), (50.0, 2e-2)])
def test_margins_of_a_p_loop_by_hand(k, td):
    # k_i = 0: L = k e^(-s T_d)/s, |L| = k/w: w_c = k, PM = 90 deg - k T_d,
    # arg L = -90 deg - w T_d = -180 deg at w_180 = pi/(2 T_d), GM = w_180/k
    m = design.pi_margins(k, 0.0, td, 0.0)
    assert m.omega_c == pytest.approx(k, rel=TOOL_W_TOL_REL)
    assert m.pm_deg == pytest.approx(90.0 - math.degrees(k * td), abs=TOOL_PM_TOL_DEG)
    assert m.omega_180 == pytest.approx(math.pi / (2.0 * td), rel=TOOL_W_TOL_REL)
    assert m.gm == pytest.approx(math.pi / (2.0 * td) / k, rel=TOOL_GM_TOL_REL)


def test_margins_of_a_loop_that_starts_below_minus_180():
    # k/k_i < T_d + tau: arg L starts below -180 deg (np.angle's +180 branch)
    # and the loop has a negative margin; PM must still be 180 + arg L
    k, ki, td, tau = 10.0, 50.0, 1e-3, 1.0
    got_w, got_pm, got_w180, got_gm = margins(k, ki, td, tau)
    assert got_pm < 0.0
    m = design.pi_margins(k, ki, td, tau)
    assert m.omega_c == pytest.approx(got_w, rel=TOOL_W_TOL_REL)
    assert m.pm_deg == pytest.approx(got_pm, abs=TOOL_PM_TOL_DEG)
    assert m.omega_180 == got_w180 and m.gm == got_gm


def test_the_rule_by_hand_without_lag():
    # T_d = 1 ms, w_c = 100 rad/s, PM = 45: phi = 45 - 5.7296 deg,
    # k = 100 cos(phi), k_i = k 100 tan(phi) = 100^2 sin(phi)
    phi = math.radians(45.0 - math.degrees(0.1))
    d = design.pi_design_bandwidth(100.0, 45.0, 1e-3, 0.0)
    assert d.phi_deg == pytest.approx(math.degrees(phi), rel=1e-12)
    assert d.k == pytest.approx(100.0 * math.cos(phi), rel=1e-12)
    assert d.ki == pytest.approx(1e4 * math.sin(phi), rel=1e-12)


# ---- delay and lag: more of either, smaller k_i for the same margin ------------------------

def test_more_delay_means_smaller_ki():
    pm = 45.0
    for given in ("k", "bandwidth"):
        def ki(dt, velocity, tau=0.0):
            td = design.pi_delay(dt, velocity)
            d = (design.pi_design_gain(100.0, pm, td, tau) if given == "k"
                 else design.pi_design_bandwidth(200.0, pm, td, tau))
            # each design meets the margin, checked here
            assert margins(d.k, d.ki, td, tau)[1] == pytest.approx(pm, abs=PM_TOL_DEG)
            return d.ki
        sample, mean = ki(1e-3, "sample"), ki(1e-3, "mean")
        assert sample > mean                              # T_d dt/2 -> dt
        assert ki(1e-3, "mean", tau=5e-4) < mean          # an actuator lag
        assert ki(2e-3, "mean") < mean                    # a slower loop
        # T_d is all that counts: a sampled velocity at 2 ms is an encoder at 1 ms
        assert ki(2e-3, "sample") == pytest.approx(mean, rel=1e-12)


def test_delay_of_each_velocity_kind():
    assert design.pi_delay(1e-3, "mean") == pytest.approx(1e-3)
    assert design.pi_delay(1e-3, "sample") == pytest.approx(5e-4)
    with pytest.raises(ValueError, match="mean, sample"):
        design.pi_delay(1e-3, "filtered")


# ---- impossible requests and bad usage: exit 2 -----------------------------------------------

def test_impossible_bandwidth_says_the_largest_pm_and_crossover(capsys):
    # T_d = 1 ms: at 1000 rad/s the delay takes 1 rad = 57.2958 deg, so at most
    # 90 - 57.2958 = 32.7 deg; 45 deg needs w T_d <= pi/4, w <= 785.398 rad/s
    status, out, err = run_cli(["--bandwidth", "1000", "--pm", "45"], capsys)
    assert status == 2 and out == ""
    assert err.startswith("epac-gains: error: no PI reaches a phase margin of 45 deg "
                          "at a crossover of 1000 rad/s")
    best_pm = 90.0 - math.degrees(1.0)
    w_max = (math.pi / 4.0) / 1e-3
    assert f"largest phase margin at 1000 rad/s is {best_pm:.4g} deg" in err
    assert f"largest crossover for 45 deg is {w_max:.6g} rad/s" in err
    assert "Traceback" not in err
    # the bounds are the edge: just inside designs, just outside does not
    design.pi_design_bandwidth(0.999 * w_max, 45.0, 1e-3)
    with pytest.raises(design.PiDesignError):
        design.pi_design_bandwidth(1.001 * w_max, 45.0, 1e-3)
    d = design.pi_design_bandwidth(1000.0, 0.999 * best_pm, 1e-3)
    assert margins(d.k, d.ki, 1e-3, 0.0)[1] == pytest.approx(0.999 * best_pm, abs=1e-6)


def test_impossible_k_says_the_largest_k(capsys):
    # with k_i -> 0 the loop is k/s e^(-s T_d): 45 deg needs k T_d < pi/4
    status, _, err = run_cli(["--k", "2000", "--pm", "45"], capsys)
    assert status == 2
    k_max = (math.pi / 4.0) / 1e-3
    assert f"k must stay below {k_max:.6g} 1/s for 45 deg" in err
    # k = 700 1/s: the largest PM is that of the P loop, crossover 700 rad/s
    status, _, err = run_cli(["--k", "700", "--pm", "60"], capsys)
    assert status == 2
    assert f"largest phase margin at k = 700 1/s is {90.0 - math.degrees(0.7):.4g} deg" in err
    # with a lag the same edge, found here by bisection on the P loop's phase
    tau, td = 2e-3, 1e-3
    w_max = bisect(lambda w: 45.0 - math.degrees(w * td + math.atan(w * tau)), 1e-3, 1e4)
    k_max = w_max * math.sqrt(1.0 + (w_max * tau) ** 2)
    design.pi_design_gain(0.999 * k_max, 45.0, td, tau)
    with pytest.raises(design.PiDesignError, match=f"below {k_max:.6g} 1/s"):
        design.pi_design_gain(1.001 * k_max, 45.0, td, tau)


def test_pm_of_90_or_more_is_out_of_reach(capsys):
    status, _, err = run_cli(["--bandwidth", "10", "--pm", "95"], capsys)
    assert status == 2 and "no PI reaches a phase margin of 95 deg" in err
    status, _, err = run_cli(["--k", "10", "--pm", "90"], capsys)
    assert status == 2 and "no k reaches 90 deg" in err


@pytest.mark.parametrize("argv", [
    [],                                            # neither --bandwidth nor --k
    ["--bandwidth", "100", "--k", "100"],          # both
    ["--k", "0"], ["--k", "-5"], ["--k", "nan"], ["--bandwidth", "inf"],
    ["--k", "100", "--pm", "0"], ["--k", "100", "--pm", "-10"],
    ["--k", "100", "--pm", "nan"],
    ["--k", "100", "--dt", "0"], ["--k", "100", "--tau", "-1e-3"],
    ["--k", "100", "--velocity", "filtered"], ["--k", "100", "--m", "0"],
    ["--k", "100", "--emit", "xml"], ["--k", "abc"], ["--no-such-option"],
])
def test_bad_usage_exits_2(argv, capsys):
    status, _, err = run_cli(argv, capsys)
    assert status == 2
    assert "error" in err and "Traceback" not in err


# ---- the firmware's bounds -----------------------------------------------------------------

def test_k_dt_above_one_fails_naming_the_bound(capsys):
    # sampled velocity, T_d = 0.5 ms: at 1500 rad/s, 20 deg the rule gives
    # k = 1500 cos(70 - 42.97 deg) = 1336 1/s, k dt = 1.34 > 1
    phi = math.radians(70.0 - math.degrees(1500.0 * 5e-4))
    k = 1500.0 * math.cos(phi)
    assert k * 1e-3 > 1.0
    status, out, _ = run_cli(["--bandwidth", "1500", "--pm", "20",
                              "--velocity", "sample"], capsys)
    assert status == 1
    assert f"verdict: FAIL (k*dt <= 1: k dt = {k * 1e-3:.6g})" in out
    assert "VIOLATED" in out
    # with --emit the values still come, the FAIL goes to stderr even with -q
    status, out, err = run_cli(["--bandwidth", "1500", "--pm", "20", "--velocity",
                                "sample", "--emit", "-q"], capsys)
    assert status == 1 and out.startswith("param-write k ")
    assert "epac-gains pi: verdict: FAIL (k*dt <= 1" in err


def test_k_below_the_floor_fails(capsys):
    status, out, _ = run_cli(["--k", "0.05"], capsys)
    assert status == 1
    assert "verdict: FAIL (k >= 0.1: k = 0.05 1/s)" in out
    status, out, _ = run_cli(["--bandwidth", "0.05"], capsys)   # k ~ w_c cos(phi)
    assert status == 1 and "verdict: FAIL (k >= 0.1" in out


def test_bounds_table():
    d = design.pi_design_gain(100.0, 45.0, 1e-3)
    res = gains_pi.PiResult(d, design.pi_margins(d.k, d.ki, d.td, d.tau), 1e-3, "mean", 10.0)
    assert res.failed() == []
    bad = gains_pi.PiResult(design.PiDesign(2000.0, -1.0, 1.0, 45.0, 1.0, 1e-3, 0.0, "k"),
                            res.margins, 1e-3, "mean", 10.0)
    assert bad.failed() == ["k*dt <= 1", "ki >= 0"]
    assert gains_pi._verdict(bad) == ("verdict: FAIL (k*dt <= 1, ki >= 0: k dt = 2, "
                                      "k_i = -1 1/s^2)")


# ---- the firmware's default ki -----------------------------------------------------------

def test_default_ki_is_the_rule_at_the_defaults(capsys):
    """EPAC_DEFAULT_KI = the rule at k = 100 1/s, PM = 45 deg, dt = 1 ms,
    tau = 0, an encoder (T_d = dt), to 4 significant digits."""
    header_ki = header_define(DEFAULTS_H, "EPAC_DEFAULT_KI")
    assert model.firmware_defaults()["ki"] == header_ki
    assert header_define(DEFAULTS_H, "EPAC_DEFAULT_K") == 100.0
    d = design.pi_design_gain(100.0, 45.0, design.pi_delay(1e-3, "mean"), 0.0)
    assert float(f"{d.ki:.4g}") == float(f"{header_ki:.4g}")
    # the defaults of the command are the firmware's: --k 100 alone gives it
    k, ki = emitted(["--k", "100"], capsys)
    assert k == 100.0 and float(f"{ki:.4g}") == float(f"{header_ki:.4g}")
    # and the constant as written meets 45 deg, measured here
    assert margins(100.0, header_ki, 1e-3, 0.0)[1] == pytest.approx(45.0, abs=1e-3)


def test_dt_default_is_the_firmware_control_rate():
    rate = header_define(CONFIG_H, "EPAC_CTRL_RATE_HZ_DEFAULT")
    assert model.ctrl_rate_hz_default() == rate
    args = gains_pi.build_parser().parse_args(["--k", "100"])
    assert args.dt == pytest.approx(1.0 / rate, rel=1e-15)
    assert args.m == header_define(DEFAULTS_H, "EPAC_DEFAULT_M")
    assert (args.pm, args.tau, args.velocity) == (45.0, 0.0, "mean")


def test_missing_config_header_is_a_clear_error(tmp_path, monkeypatch):
    monkeypatch.setenv("EPAC_CONFIG", str(tmp_path / "nope.h"))
    model.ctrl_rate_hz_default.cache_clear()
    try:
        assert gains.run(["pi", "--k", "100"]) == 2
        bad = tmp_path / "bad.h"
        bad.write_text("#define EPAC_CTRL_RATE_HZ_DEFAULT 1000u\n")
        monkeypatch.setenv("EPAC_CONFIG", str(bad))
        model.ctrl_rate_hz_default.cache_clear()
        with pytest.raises(model.BadInput, match=r"bad.h:1: EPAC_CTRL_RATE_HZ_DEFAULT"):
            model.ctrl_rate_hz_default()
    finally:
        monkeypatch.delenv("EPAC_CONFIG")
        model.ctrl_rate_hz_default.cache_clear()


# ---- output -------------------------------------------------------------------------------

def test_report_has_k_ki_pm_gm_with_units(capsys):
    status, out, _ = run_cli(["--k", "100", "--tau", "1e-4", "--m", "12"], capsys)
    assert status == 0
    for text in ("k   = 100 ", " 1/s ", "k_i = ", " 1/s^2 ", "phase margin", "PM",
                 "gain margin", "GM", " dB)", "crossover", "rad/s", "m k   = 1200 N*s/m",
                 "T_d = dt = 0.001 s", "tau = 0.0001 s", "verdict: PASS"):
        assert text in out, text
    figures = report_figures(out)
    assert figures["k"] == 100.0
    assert figures["pm"] == pytest.approx(45.0, abs=PRINTED_PM_TOL_DEG + TOOL_PM_TOL_DEG)


def test_emit_formats(capsys):
    k, ki = emitted(["--k", "100"], capsys)
    status, out, err = run_cli(["--k", "100", "--emit", "sil"], capsys)
    assert status == 0
    assert out == f"--set k={model.format_value(k)} --set ki={model.format_value(ki)}\n"
    assert err == "epac-gains pi: verdict: PASS\n"
    status, out, _ = run_cli(["--k", "100", "--emit", "master"], capsys)
    assert out == f"param-write k 100\nparam-write ki {model.format_value(ki)}\n"


def test_help_explains_units(capsys):
    assert gains.run(["pi", "--help"]) == 0
    out = capsys.readouterr().out
    for text in ("[rad/s]", "[1/s]", "[1/s^2]", "[deg]", "--velocity", "T_d = dt",
                 "param-write k VALUE", "exit status", "k dt <= 1"):
        assert text in out, text
    assert gains.run(["--help"]) == 0
    assert "epac-gains pi" in capsys.readouterr().out


def test_without_pi_the_command_is_unchanged(capsys):
    assert gains.run([]) == 0
    # the check's report, with the firmware's validation of the same values
    assert capsys.readouterr().out == gains.format_report(
        design.analyse(model.PAPER), fw=fwcheck.check(model.PAPER.as_dict()))
    assert gains.run(["--k", "100", "--emit", "master", "--quiet"]) == 0
    assert "ki" not in capsys.readouterr().out
    assert gains.run(["--pm", "45"]) == 2          # pi's options belong to pi


def test_module_runs_pi():
    proc = subprocess.run(
        [sys.executable, "-m", "epac_tools.gains", "pi", "--k", "100", "--emit", "-q"],
        capture_output=True, text=True, cwd=str(TOOLS_DIR), timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("param-write k 100\nparam-write ki ")
