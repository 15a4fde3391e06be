"""Tests of epac-gains against values computed by hand from the paper.

Hand derivation used throughout (paper's plant, m=10, sigma0=100, sigma1=10,
sigma2=0.4):
  A = [[-1.04, -10], [1, 0]], b = (1, -1)^T, c = (1, 0)
  A - L c = [[-1.04 - l1, -10], [1 - l2, 0]]
  det(sI - A + Lc) = s^2 + (1.04 + l1) s + 10 (1 - l2)
  numerator c adj(sI - A + Lc) b = s*b1 + (-10)*b2 = s + 10, whatever L is:
  the zero sits at -sigma0/sigma1 = -10 for every L.
  With G = (s + 10)/(s^2 + d1 s + d0):
  Re G(jw) = (10 d0 + (d1 - 10) w^2) / |den(jw)|^2, w^2 Re G -> d1 - 10.
"""

import json
import math
import pathlib
import subprocess
import sys

import numpy as np
import pytest

from epac_tools import design, gains, model
from epac_tools.model import PAPER

TIGHT = 1e-9      # exact arithmetic up to rounding
PAPER_TOL = 1e-4  # the paper prints 4-5 significant digits


def _quadratic_roots(d1, d0):
    disc = d1 * d1 - 4.0 * d0
    r = math.sqrt(disc)
    return sorted([(-d1 - r) / 2.0, (-d1 + r) / 2.0])


# ---- the paper's gains ------------------------------------------------------

@pytest.fixture
def paper():
    return design.analyse(PAPER, vmax=10.0)


def test_state_space_matrices(paper):
    np.testing.assert_allclose(paper.A, [[-1.04, -10.0], [1.0, 0.0]],
                               atol=TIGHT)
    np.testing.assert_allclose(paper.b.ravel(), [1.0, -1.0], atol=TIGHT)
    np.testing.assert_allclose(paper.c.ravel(), [1.0, 0.0], atol=TIGHT)
    assert paper.observable and paper.obs_rank == 2
    # [c; cA] = [[1, 0], [-1.04, -10]], determinant -10
    np.testing.assert_allclose(paper.obs_matrix, [[1, 0], [-1.04, -10]],
                               atol=TIGHT)


def test_paper_observer_matrix_and_poles(paper):
    np.testing.assert_allclose(paper.F, [[-15.0, -10.0], [0.3333, 0.0]],
                               atol=TIGHT)
    # s^2 + 15 s + 3.333 by the quadratic formula
    expected = _quadratic_roots(15.0, 3.333)
    got = sorted(np.real(paper.poles))
    np.testing.assert_allclose(got, expected, rtol=TIGHT)
    np.testing.assert_allclose(np.imag(paper.poles), 0.0, atol=TIGHT)
    np.testing.assert_allclose(got, [-14.7744, -0.2256], atol=PAPER_TOL)
    assert paper.hurwitz


def test_paper_transfer_function(paper):
    np.testing.assert_allclose(paper.num, [1.0, 10.0], atol=TIGHT)
    np.testing.assert_allclose(paper.den, [1.0, 15.0, 3.333], atol=TIGHT)
    # the paper rounds the constant term to 3.3333 (= 10/3 with l2 = 2/3)
    assert abs(paper.den[2] - 3.3333) < 1e-3
    np.testing.assert_allclose(np.real(paper.zeros), [-10.0], atol=TIGHT)
    assert not paper.cancelled


def test_paper_is_spr_by_frequency(paper):
    s = paper.spr
    assert s.spr and s.hurwitz and s.exact_positive
    assert s.relative_degree == 1
    assert s.grid_min_re > 0.0
    # w^2 Re G -> d1 - 10 = 5; G(0) = 10 / 3.333
    assert s.w2_re_limit == pytest.approx(5.0, abs=TIGHT)
    assert s.re_at_zero == pytest.approx(10.0 / 3.333, rel=TIGHT)
    # spot values against the hand formula (33.33 + 5 w^2) / |den|^2
    for w in (0.1, 1.0, 3.0, 30.0):
        den = complex(3.333 - w * w, 15.0 * w)
        hand = (33.33 + 5.0 * w * w) / abs(den) ** 2
        got = design.real_part(paper.num, paper.den, np.array([w]))[0]
        assert got == pytest.approx(hand, rel=1e-12)


def test_paper_kyp_certificate(paper):
    k = paper.kyp
    assert k.found
    P, Q = k.P, k.Q
    np.testing.assert_allclose(P, P.T, atol=TIGHT)
    np.testing.assert_allclose(P @ paper.b, paper.c.T, atol=TIGHT)
    np.testing.assert_allclose(Q, -(P @ paper.F + paper.F.T @ P), atol=TIGHT)
    assert np.min(np.linalg.eigvalsh(P)) > 0.0
    assert np.min(np.linalg.eigvalsh(Q)) > 0.0
    assert k.lambda_min_Q == pytest.approx(np.min(np.linalg.eigvalsh(Q)))
    # P b = c^T with b = (1, -1): p11 - p12 = 1, p12 - p22 = 0, so
    # P(t) = [[1 + t, t], [t, t]]. Brute-force t: nothing beats the tool.
    best = -np.inf
    for t in np.linspace(0.0, 20.0, 20001):
        Pt = np.array([[1.0 + t, t], [t, t]])
        lam = np.min(np.linalg.eigvalsh(-(Pt @ paper.F + paper.F.T @ Pt)))
        best = max(best, lam)
    assert k.lambda_min_Q >= best - 1e-9
    assert k.lambda_min_Q == pytest.approx(best, rel=1e-6)
    assert k.lambda_min_Q == pytest.approx(0.21154, abs=1e-5)


def test_paper_inequality_bounds(paper):
    q = paper.ineq
    lam = paper.kyp.lambda_min_Q
    # sigma0 V_M / f_m = 100*10/50 = 20            -> 20^2 = 400
    # sigma1 sigma0 V_M/(m f_m) = 10*100*10/(10*50) = 20, sigma0/m = 10
    #                                              -> 30^2 = 900
    assert q.ko_numerator == pytest.approx(400.0, rel=TIGHT)
    assert q.k_numerator == pytest.approx(900.0, rel=TIGHT)
    assert q.ko_bound == pytest.approx(800.0 / lam, rel=TIGHT)
    assert q.k_bound == pytest.approx(3600.0 / lam, rel=TIGHT)
    # the paper's gains do not meet these sufficient conditions ...
    assert not q.ko_met and not q.k_met
    # ... and the tool does not change them
    assert paper.params.ko == 10.0 and paper.params.k == 100.0


def test_inequality_bounds_scale_with_vmax():
    # V_M = 1: (100/50)^2 = 4, (10*100/(10*50) + 10)^2 = 12^2 = 144
    q = design.stability_inequalities(PAPER, lambda_m=2.0, vmax=1.0)
    assert q.ko_bound == pytest.approx(4.0 / 1.0)
    assert q.k_bound == pytest.approx(144.0 / 0.5)
    strong = PAPER.replace(ko=5.0, k=300.0)
    q = design.stability_inequalities(strong, lambda_m=2.0, vmax=1.0)
    assert q.ko_met and q.k_met
    q = design.stability_inequalities(PAPER, lambda_m=0.0, vmax=1.0)
    assert math.isinf(q.k_bound) and not q.k_met


def test_paper_cli_passes(capsys):
    assert gains.run([]) == 0
    out = capsys.readouterr().out
    assert "verdict: PASS" in out
    assert "(s + 10) / (s^2 + 15 s + 3.333)" in out
    assert "not met" in out
    # --strict counts the inequalities, which the paper's gains miss
    assert gains.run(["--strict"]) == 1


# ---- gain sets that are not SPR ------------------------------------------------

def test_stable_but_not_spr():
    # l1 = 0.96, l2 = 0.6: d1 = 1.04 + 0.96 = 2, d0 = 10 (1 - 0.6) = 4.
    # Poles -1 +/- j sqrt(3): the observer is stable. But
    # Re G(jw) = (40 - 8 w^2)/|den|^2 < 0 for w > sqrt(5), and
    # w^2 Re G -> d1 - 10 = -8: not SPR, so no KY certificate exists.
    res = design.analyse(PAPER.replace(l1=0.96, l2=0.6))
    assert res.hurwitz
    np.testing.assert_allclose(sorted(np.imag(res.poles)),
                               [-math.sqrt(3.0), math.sqrt(3.0)], atol=TIGHT)
    np.testing.assert_allclose(np.real(res.poles), [-1.0, -1.0], atol=TIGHT)
    assert not res.spr.spr
    assert not res.spr.exact_positive
    assert res.spr.grid_min_re < 0.0
    assert res.spr.w2_re_limit == pytest.approx(-8.0, abs=TIGHT)
    w = 3.0  # 40 - 72 = -32 over |4 - 9 + 6j|^2 = 61
    got = design.real_part(res.num, res.den, np.array([w]))[0]
    assert got == pytest.approx(-32.0 / 61.0, rel=1e-12)
    assert not res.kyp.found and res.kyp.lambda_min_Q <= 0.0
    assert gains.run(["--l1", "0.96", "--l2", "0.6"]) == 1


def test_rhp_pole_not_spr(capsys):
    # l2 = 1.5: d0 = 10 (1 - 1.5) = -5, den = s^2 + 15 s - 5 has a root at
    # (-15 + sqrt(245))/2 = +0.326 > 0. (The zero cannot leave the LHP: it
    # is -sigma0/sigma1 for any L.)
    res = design.analyse(PAPER.replace(l2=1.5))
    assert not res.hurwitz and not res.spr.spr and not res.kyp.found
    assert max(np.real(res.poles)) == pytest.approx(
        (-15.0 + math.sqrt(245.0)) / 2.0, rel=1e-9)
    assert gains.run(["--l2", "1.5"]) == 1
    assert "verdict: FAIL" in capsys.readouterr().out


# ---- pole placement -------------------------------------------------------------

def test_place_real_poles_by_hand():
    # poles -10, -5: s^2 + 15 s + 50 -> l1 = 15 - 1.04, 10 (1 - l2) = 50
    p = design.place(PAPER, [-10.0, -5.0])
    assert p.l1 == pytest.approx(13.96, abs=TIGHT)
    assert p.l2 == pytest.approx(-4.0, abs=TIGHT)
    res = design.analyse(p)
    np.testing.assert_allclose(sorted(np.real(res.poles)), [-10.0, -5.0],
                               atol=TIGHT)


def test_place_round_trip_paper_poles():
    poles = design.analyse(PAPER).poles
    p = design.place(PAPER.replace(l1=0.0, l2=0.0), poles)
    assert p.l1 == pytest.approx(PAPER.l1, abs=TIGHT)
    assert p.l2 == pytest.approx(PAPER.l2, abs=TIGHT)


def test_place_complex_pair():
    # -3 +/- 2j: s^2 + 6 s + 13 -> l1 = 6 - 1.04 = 4.96, l2 = 1 - 1.3 = -0.3.
    # Re G numerator 130 - 4 w^2 turns negative: stable, not SPR.
    p = design.place(PAPER, [-3 + 2j, -3 - 2j])
    assert p.l1 == pytest.approx(4.96, abs=TIGHT)
    assert p.l2 == pytest.approx(-0.3, abs=TIGHT)
    res = design.analyse(p)
    np.testing.assert_allclose(sorted(res.poles, key=lambda z: z.imag),
                               [-3 - 2j, -3 + 2j], atol=TIGHT)
    assert res.hurwitz and not res.spr.spr
    assert gains.run(["--place", "-3+2j", "-3-2j"]) == 1


def test_place_on_zero_makes_first_order():
    # pole on -sigma0/sigma1 = -10 cancels the zero: G_o = 1/(s + 5)
    res = design.analyse(design.place(PAPER, [-10.0, -5.0]))
    assert len(res.cancelled) == 1
    assert res.cancelled[0] == pytest.approx(-10.0, abs=1e-6)
    np.testing.assert_allclose(res.min_num, [1.0], atol=1e-9)
    np.testing.assert_allclose(res.min_den, [1.0, 5.0], atol=1e-6)
    assert res.spr.spr
    # the supremum of lambda_min(Q) is 5 here and only approached
    assert res.kyp.found and not res.kyp.attained
    assert 4.99 < res.kyp.lambda_min_Q < 5.0
    np.testing.assert_allclose(res.kyp.P @ res.b, res.c.T, atol=1e-8)


def test_place_cli_reruns_checks(capsys, tmp_path):
    out_json = tmp_path / "g.json"
    assert gains.run(["--place", "zero", "-5", "--json", str(out_json)]) == 0
    text = capsys.readouterr().out
    assert "pole-zero cancellation" in text
    doc = json.loads(out_json.read_text())
    assert doc["pass"] is True
    assert doc["L"] == pytest.approx([13.96, -4.0])
    assert sorted(r for r, _ in doc["observer_poles"]) == pytest.approx(
        [-10.0, -5.0])
    assert doc["placed_poles"] == [[-10.0, 0.0], [-5.0, 0.0]]


def test_placement_rejects_non_conjugate():
    with pytest.raises(ValueError):
        design.place(PAPER, [-3 + 2j, -3 + 2j])


# ---- bad input -> exit 2 ------------------------------------------------------------

@pytest.mark.parametrize("argv", [
    ["--m", "0"],
    ["--m", "-10"],
    ["--m", "nan"],
    ["--sigma0", "inf"],
    ["--sigma0", "0"],
    ["--sigma1", "-1"],
    ["--kba", "1"],
    ["--gamma", "0"],
    ["--fc", "300"],          # Coulomb above static friction
    ["--l1", "abc"],
    ["--vmax", "0"],
    ["--vmax", "nan"],
    ["--place", "-3+2j", "-3+2j"],
    ["--place", "-1", "what"],
    ["--place", "-1", "-2", "--l1", "3"],
    ["--place", "-1"],
    ["--no-such-option"],
])
def test_bad_input_exits_2(argv, capsys):
    assert gains.run(argv) == 2
    err = capsys.readouterr().err
    assert "error" in err


@pytest.mark.parametrize("argv, needle", [
    (["--place", "1e200", "1e200"], "--place"),
    (["--place", "-1e200", "-1e200"], "--place"),
    (["--place", "-1e300", "-1"], "poles -1e+300, -1"),
    (["--m", "1e-320"], "m = 1e-320 kg"),
    (["--m", "1e-300", "--sigma0", "1e10"], "sigma0 = 10000000000 N/m"),
    (["--sigma0", "1e300"], "sigma0 = 1e+300 N/m"),
])
def test_numbers_beyond_double_precision_exit_2(argv, needle, capsys):
    # these ended in a numpy LinAlgError / OverflowError traceback
    assert gains.run(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("epac-gains: error: "), err
    assert needle in err and "double precision" in err, err


def test_huge_vmax_gives_an_unmet_bound_not_a_crash(capsys):
    # (sigma0 V_M / f_m)^2 overflows: the bound is infinite (null in JSON)
    assert gains.run(["--vmax", "1e300", "--json", "-"]) == 0
    q = json.loads(capsys.readouterr().out)["inequalities"]
    assert q["ko_bound"] is None and q["ko_met"] is False
    assert q["k_bound"] is None and q["k_met"] is False


def test_observability_rank_is_scale_free():
    obs = np.array([[1.0, 0.0], [-1.04, -1e299]])
    assert design.observability_rank(obs) == 2
    assert design.observability_rank(np.array([[1.0, 0.0], [2.0, 0.0]])) == 1
    assert design.observability_rank(np.zeros((2, 2))) == 0


def test_negative_option_values_in_both_spellings(capsys):
    # '--l1 -1e9' was refused by argparse while '--l1=-1e9' worked
    assert gains.run(["--l1=-1e9", "--json", "-"]) == 1
    joined = json.loads(capsys.readouterr().out)
    assert gains.run(["--l1", "-1e9", "--json", "-"]) == 1
    spaced = json.loads(capsys.readouterr().out)
    assert spaced["params"]["l1"] == joined["params"]["l1"] == -1e9
    assert spaced == joined
    # every value that may be negative: l1, l2, and the placed poles
    assert gains.run(["--l2", "-4e0", "--l1", "13.96", "--json", "-"]) == 0
    assert json.loads(capsys.readouterr().out)["params"]["l2"] == -4.0
    assert gains.run(["--place", "-1e1", "-5e0", "--json", "-"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert sorted(r for r, _ in doc["observer_poles"]) == pytest.approx([-10.0, -5.0])
    assert gains.run(["--place", "-3+2j", "-3-2j", "--json", "-"]) == 1   # not SPR
    doc = json.loads(capsys.readouterr().out)
    assert doc["placed_poles"] == [[-3.0, 2.0], [-3.0, -2.0]]
    # a negative value where the rule forbids it gets the rule, not a usage error
    assert gains.run(["--m", "-1e3"]) == 2
    assert "m (moving mass) must be > 0" in capsys.readouterr().err
    assert gains.run(["--vmax", "-1e1"]) == 2
    assert "--vmax must be a finite speed > 0" in capsys.readouterr().err
    assert gains.run(["--m", "-inf"]) == 2
    assert "must be finite" in capsys.readouterr().err


def test_bad_input_message_names_parameter(capsys):
    assert gains.run(["--m", "0"]) == 2
    err = capsys.readouterr().err
    assert "m (moving mass) must be > 0" in err


# ---- output formats -------------------------------------------------------------------

def test_emit_sil_format(capsys):
    assert gains.run(["--emit", "sil", "--quiet"]) == 0
    captured = capsys.readouterr()
    assert captured.out == ("--set l1=13.96 --set l2=0.6667 --set k=100 "
                            "--set ko=10 --set gamma=0.1\n")
    assert captured.err == ""


def test_emit_sil_after_placement(capsys):
    assert gains.run(["--place", "-10", "-5", "--emit", "sil"]) == 0
    captured = capsys.readouterr()
    assert captured.out.startswith("--set l1=13.96 --set l2=-4 --set k=100")
    assert "verdict: PASS" in captured.err


def test_emit_master_format(capsys):
    assert gains.run(["--emit", "master", "--emit-all", "--k", "250"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == len(model.PARAM_NAMES)
    assert lines[0] == "param-write m 10"
    assert "param-write k 250" in lines
    parsed = dict(model.parse_master_line(line) for line in lines)
    assert parsed == pytest.approx(PAPER.replace(k=250.0).as_dict())


def test_json_stdout_has_all_figures(capsys):
    assert gains.run(["--json", "-", "--quiet"]) == 0
    doc = json.loads(capsys.readouterr().out)
    np.testing.assert_allclose(doc["A_minus_Lc"], [[-15, -10], [0.3333, 0]],
                               atol=TIGHT)
    assert doc["G_o"]["num"] == pytest.approx([1, 10])
    assert doc["G_o"]["den"] == pytest.approx([1, 15, 3.333])
    assert doc["kyp"]["lambda_min_Q"] == pytest.approx(0.21154, abs=1e-5)
    assert doc["inequalities"]["ko_numerator"] == pytest.approx(400)
    assert doc["checks"] == {"observable": True, "observer_hurwitz": True,
                             "spr_frequency": True, "kyp_certificate": True}
    assert doc["emit"]["sil"].startswith("--set l1=13.96")


def test_json_is_strict_when_figures_are_infinite(capsys):
    # not SPR: lambda_m <= 0 makes the bounds infinite -> null in JSON
    assert gains.run(["--l2", "1.5", "--json", "-", "-q"]) == 1
    text = capsys.readouterr().out
    doc = json.loads(text, parse_constant=lambda c: pytest.fail(c))
    assert doc["pass"] is False
    assert doc["inequalities"]["ko_bound"] is None


TOOLS_DIR = pathlib.Path(model.__file__).resolve().parents[1]


def test_module_runs_as_command():
    proc = subprocess.run(
        [sys.executable, "-m", "epac_tools.gains", "--emit", "sil", "-q"],
        capture_output=True, text=True, cwd=str(TOOLS_DIR), timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("--set l1=13.96 ")


def test_installed_console_script():
    script = pathlib.Path(sys.executable).parent / "epac-gains"
    if not script.exists():
        pytest.skip("epac-gains not installed in this interpreter's venv")
    proc = subprocess.run([str(script), "--l1", "0.96", "--l2", "0.6"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 1
    assert "verdict: FAIL (spr_frequency, kyp_certificate)" in proc.stdout


def test_help_explains_units(capsys):
    assert gains.run(["--help"]) == 0
    out = capsys.readouterr().out
    for text in ("[kg]", "[N/m]", "[m/s]", "param-write NAME VALUE",
                 "exit status"):
        assert text in out


def test_ko_injection_sign_report(paper):
    """Pre-sliding observer error matrix A - Lc - s k_o b c for the paper's
    numbers, by hand: b c = [[1, 0], [-1, 0]], A - Lc = [[-15, -10],
    [1/3, 0]] (l2 = 0.6667 gives 0.3333).
    s = +1: [[-25, -10], [10.3333, 0]], s^2 + 25 s + 103.333 = 0,
            roots (-25 +- sqrt(625 - 413.333)) / 2 = -5.2256, -19.7744;
    s = -1: [[-5, -10], [-9.6667, 0]],  s^2 + 5 s - 96.667 = 0,
            roots (-5 +- sqrt(25 + 386.667)) / 2 = +7.6448, -12.6448."""
    inj = paper.injection
    plus = inj["ko_sign_plus1"]
    minus = inj["ko_sign_minus1_as_printed"]
    np.testing.assert_allclose(plus["matrix"], [[-25, -10], [10.3333, 0]], atol=1e-9)
    np.testing.assert_allclose(minus["matrix"], [[-5, -10], [-9.6667, 0]], atol=1e-9)
    np.testing.assert_allclose(sorted(e[0] for e in plus["eigenvalues"]),
                               [-19.7744, -5.2256], atol=1e-3)
    np.testing.assert_allclose(sorted(e[0] for e in minus["eigenvalues"]),
                               [-12.6448, 7.6448], atol=1e-3)
    assert plus["hurwitz"] is True and minus["hurwitz"] is False
    text = gains.format_report(paper)
    assert "NOT Hurwitz" in text and "eq. (14) as printed" in text
