"""The output-error fit of the pre-sliding parameters: on positions that the
project's plant model gives for known parameters (with an encoder's
quantisation and noise), sigma0 and sigma1 come back within their
intervals from a guess that is off; k_ba is reported as not identified
when the forces never reach its blend; a plant outside the model class is
said to be."""

from __future__ import annotations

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
