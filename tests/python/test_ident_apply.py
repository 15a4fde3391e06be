"""epac-ident apply: an identification written into a live drive, all or
nothing, saved; a refused value leaves the drive as it was; --dry-run
prints the writes and needs no bus."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest

from epac_tools import ident_apply
from epac_tools.cli import BadInput
from live_sil import IDENT, PLANT, live_sil

ROOT = Path(__file__).resolve().parents[2]
MASTER = ROOT / ".venv" / "bin" / "epac-master"
NODE = 4


@pytest.fixture
def live(tmp_path):
    yield from live_sil(tmp_path, NODE, PLANT)


def ident_json(path: Path, **values) -> Path:
    """An ident.json with the given values (None: not identified)."""
    params = {n: {"value": values.get(n), "ci95": None, "segment": "hold"}
              for n in ident_apply.PARAM_NAMES}
    path.write_text(json.dumps({"params": params, "model_class_ok": True,
                                "model_class_notes": []}))
    return path


def bus(port: int) -> list[str]:
    return ["-i", "socketcand", "-c", "can0", "--bus-kwargs", "host=127.0.0.1", f"port={port}"]


def read_param(port: int, name: str) -> float:
    r = subprocess.run([str(MASTER), *bus(port), "param", "read", name, "--node", str(NODE),
                        "--timeout", "5"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    # "node 4 read m (id 1): Ok, value 10 kg"
    return float(r.stdout.split(", value ")[1].split()[0])


def test_apply_writes_the_model_and_the_gains_and_saves(live, tmp_path):
    proc, port = live
    path = ident_json(tmp_path / "ident.json", m=12.5, fc=42.0, fs=61.0, vs=0.004,
                      sigma2=0.9)
    r = subprocess.run([str(IDENT), "apply", str(path), *bus(port), "--node", str(NODE),
                        "--bandwidth", "150", "--timeout", "5"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "saved:" in r.stdout and "sigma0: not identified" in r.stdout
    assert read_param(port, "m") == pytest.approx(12.5)
    assert read_param(port, "fc") == pytest.approx(42.0)
    assert read_param(port, "vs") == pytest.approx(0.004)
    # the PI design for 150 rad/s at 45 deg (epac-gains pi): k near w_c
    k = read_param(port, "k")
    assert 100.0 < k < 150.0


def test_a_refused_value_leaves_the_drive_as_it_was(live, tmp_path):
    """k_ba = 1.5 is outside its range (z_ba < z_ss): the design of the gains
    for the model checks it with the firmware's own validation and refuses
    the whole set before a frame is sent (exit 2, the reason named); the
    drive is as it was."""
    proc, port = live
    before = {n: read_param(port, n) for n in ("m", "fc", "kba")}
    path = ident_json(tmp_path / "ident.json", m=12.5, fc=42.0, kba=1.5)
    r = subprocess.run([str(IDENT), "apply", str(path), *bus(port), "--node", str(NODE),
                        "--timeout", "5"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stdout + r.stderr
    assert "kba" in r.stderr and "[0, 1)" in r.stderr
    assert {n: read_param(port, n) for n in before} == before


def test_apply_writes_the_gains_for_the_identified_mass(tmp_path):
    """An axis unlike the paper's (0.5 kg, stiff bristles, 200 N of
    friction): apply writes the gains epac-gains design gives for the
    identified model, and the firmware's own validation accepts the set."""
    from epac_tools import fwcheck
    import argparse
    p = argparse.ArgumentParser()
    ident_apply.add_arguments(p)
    args = p.parse_args([str(tmp_path / "x.json"), "--dry-run"])
    model = {"m": 0.5, "fc": 200.0, "fs": 400.0}
    plan, notes = ident_apply.writes(model, args)
    names = [n for n, _ in plan]
    assert names[:3] == ["m", "fc", "fs"]
    assert {"k", "ki", "l1", "l2", "ko", "gamma"} <= set(names)
    assert fwcheck.check(dict(plan)).ok
    assert any(n.startswith("gains of epac-gains design") for n in notes)
    assert dict(plan)["mode"] == 3.0          # the robust mode, by default
    # with its adaptation of sigma1 raised, so that the estimate moves to
    # the axis's (ident_apply.ROB_GSIGMA1); 'keep' leaves the drive's
    assert dict(plan)["rob_gsigma1"] == ident_apply.ROB_GSIGMA1 == 200.0
    assert any(n.startswith("rob_gsigma1: 200 ") for n in notes), notes
    kept = p.parse_args([str(tmp_path / "x.json"), "--dry-run", "--rob-gsigma1", "keep"])
    assert "rob_gsigma1" not in dict(ident_apply.writes(model, kept)[0])
    other = p.parse_args([str(tmp_path / "x.json"), "--dry-run", "--rob-gsigma1", "6"])
    assert dict(ident_apply.writes(model, other)[0])["rob_gsigma1"] == 6.0
    with pytest.raises(SystemExit):
        p.parse_args([str(tmp_path / "x.json"), "--rob-gsigma1", "-1"])
    # bristles stiffer than the paper's observer takes at 1 ms: the robust
    # mode (the default) runs them, so they are written with it, and the
    # drive's validation takes the set
    stiff = dict(model, sigma0=1e5, sigma1=300.0)
    plan, notes = ident_apply.writes(stiff, args)
    values = dict(plan)
    assert values["sigma0"] == 1e5 and values["sigma1"] == 300.0 and values["mode"] == 3.0
    assert fwcheck.check(values).ok
    assert not fwcheck.check(dict(values, mode=0.0)).ok    # the paper mode refuses them
    # for a mode that runs the observer the static model and the mass go
    # in, sigma0 and sigma1 stay the drive's, and it says why
    args = p.parse_args([str(tmp_path / "x.json"), "--dry-run", "--mode", "adaptive"])
    plan, notes = ident_apply.writes(stiff, args)
    names = [n for n, _ in plan]
    assert "sigma0" not in names and "sigma1" not in names and "m" in names
    assert dict(plan)["mode"] == 0.0 and "rob_gsigma1" not in names
    assert fwcheck.check(dict(plan)).ok
    assert any("not written" in n and "observer" in n for n in notes), notes
    # heavily damped stiff bristles: the paper's adaptation gain designed
    # for them (~4e-12) is below the drive's range; the robust mode does
    # not run that adaptation, so it is written as the range's least, and
    # an observer mode leaves the bristles the drive's
    damped = {"m": 0.742, "fc": 36.5, "fs": 107.4, "sigma0": 5.56e6, "sigma1": 1.56e5,
              "sigma2": 30.2, "kba": 0.43}
    args_r = p.parse_args([str(tmp_path / "x.json"), "--dry-run"])
    plan, notes = ident_apply.writes(damped, args_r)
    values = dict(plan)
    assert values["sigma1"] == 1.56e5 and values["gamma"] == pytest.approx(1e-9, rel=1e-6)
    assert fwcheck.check(values).ok
    assert any(n.startswith("gamma:") and "below the drive's range" in n for n in notes)
    plan, notes = ident_apply.writes(damped, args)          # --mode adaptive
    assert "sigma1" not in dict(plan) and fwcheck.check(dict(plan)).ok
    # keep: no mode written, checked as the paper's mode takes it
    args = p.parse_args([str(tmp_path / "x.json"), "--dry-run", "--mode", "keep"])
    plan, notes = ident_apply.writes(stiff, args)
    assert "mode" not in dict(plan) and "sigma0" not in dict(plan)


def test_dry_run_prints_the_writes_without_a_bus(tmp_path, capsys):
    path = ident_json(tmp_path / "ident.json", m=8.0, fc=30.0)
    from epac_tools import ident
    assert ident.run(["apply", str(path), "--dry-run", "--bandwidth", "100"]) == 0
    out = capsys.readouterr().out
    assert "param-write m 8" in out and "param-write fc 30" in out
    assert "param-write k " in out and "param-write ki " in out
    assert "param-write mode 3" in out and "mode: robust (3)" in out
    assert "param-write rob_gsigma1 200" in out
    # as epac-sil options: the same writes but the mode (a SIL run and
    # epac-compare's rows choose it with --mode)
    assert ident.run(["apply", str(path), "--as-sil", "--bandwidth", "100"]) == 0
    words = capsys.readouterr().out.split()
    assert "m=8" in words and "fc=30" in words and not any(w.startswith("mode=") for w in words)
    assert "sigma0: not identified" in out


def test_a_file_that_is_not_an_identification_is_refused(tmp_path):
    bad = tmp_path / "x.json"
    bad.write_text('{"params": {"m": {"value": "heavy"}}}')
    with pytest.raises(BadInput):
        ident_apply.read_ident(bad)
    empty = ident_json(tmp_path / "none.json")
    with pytest.raises(BadInput, match="no identified parameter"):
        ident_apply.read_ident(empty)


def test_a_sigma2_below_the_drives_range_is_written_as_its_least(tmp_path):
    """A sigma2 whose interval reached below 0 (-0.09: no viscous friction
    seen) is written as the least the drive takes, and apply says so; the
    firmware's validation takes the set."""
    from epac_tools import fwcheck
    import argparse
    p = argparse.ArgumentParser()
    ident_apply.add_arguments(p)
    args = p.parse_args([str(tmp_path / "x.json"), "--dry-run"])
    plan, notes = ident_apply.writes({"m": 3.0, "fc": 20.0, "fs": 30.0, "sigma2": -0.09},
                                     args)
    values = dict(plan)
    assert 0.0 < values["sigma2"] < 1e-5
    assert any(n.startswith("sigma2:") and "below the drive's range" in n for n in notes)
    assert fwcheck.check(values).ok
