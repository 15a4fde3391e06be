"""The epac-sil command line: options, errors (exit 2), outputs and their
agreement, determinism.  Runs the real binary built by `make`."""
import csv
import json
import math
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SIL = ROOT / "build" / "bin" / "epac-sil"
HEADER = "t,vd,vd_dot,v,u,z,zhat,vhat,alpha,ahat"


def run(*args, check=True):
    proc = subprocess.run([str(SIL), *map(str, args)], capture_output=True, text=True)
    if check and proc.returncode != 0:
        raise AssertionError(f"epac-sil {args} exited {proc.returncode}: {proc.stderr}")
    return proc


@pytest.fixture(scope="module", autouse=True)
def binary():
    if not SIL.exists():
        pytest.fail(f"{SIL} is missing: run `make` first (make test does)")


def test_help_lists_every_parameter_name():
    out = run("--help").stdout
    for name in ["m", "sigma0", "sigma1", "sigma2", "fc", "fs", "vs", "kba", "l1", "l2",
                 "k", "ko", "gamma", "alpha_hat0", "dt", "force_max", "mode", "ko_sign",
                 "plant.sigma0", "sensor.res", "sensor.noise", "act.force_max", "act.tau"]:
        assert f"  {name} " in out, name
    for opt in ["--scenario", "--duration", "--rate", "--substeps", "--mode", "--set",
                "--seed", "--decimate", "--out"]:
        assert opt in out


@pytest.mark.parametrize("args, needle", [
    (["--scenario", "triangle"], "scenario"),
    (["--duration", "-1"], "--duration"),
    (["--duration", "abc"], "--duration"),
    (["--rate", "0"], "--rate"),
    (["--substeps", "0"], "--substeps"),
    (["--substeps", "2.5"], "--substeps"),
    (["--mode", "fast"], "--mode"),
    (["--set", "sigma0"], "NAME=VALUE"),
    (["--set", "nope=1"], "unknown parameter 'nope'"),
    (["--set", "sigma0=nan"], "not a finite number"),
    (["--set", "sigma0=-5"], "sigma0"),
    (["--set", "fs=10"], "'fs'"),
    (["--set", "l2=1.5"], "'l2'"),
    (["--set", "mode=7"], "mode"),
    (["--set", "ko_sign=0"], "ko_sign"),
    (["--set", "plant.m=0"], "mass"),
    (["--set", "sensor.noise=-1"], "noise"),
    (["--rate", "50"], "'dt'"),            # k dt = 2 > 1
    (["--seed", "-3"], "--seed"),
    (["--decimate", "0"], "--decimate"),
    (["--bogus", "1"], "unknown option"),
    (["--duration"], "needs a value"),
    (["stray"], "unexpected argument"),
    (["--scenario", "file:/nonexistent/traj.csv"], "/nonexistent/traj.csv"),
])
def test_bad_options_exit_2_with_a_clear_message(args, needle, tmp_path):
    proc = run("--out", tmp_path / "o", *args, check=False)
    assert proc.returncode == 2, proc.stderr
    assert "epac-sil: error:" in proc.stderr
    assert needle in proc.stderr
    assert not (tmp_path / "o" / "trace.csv").exists()


def read_trace(path):
    with open(path, newline="") as f:
        lines = f.read().splitlines()
    assert lines[0] == HEADER
    rows = [list(map(float, r)) for r in csv.reader(lines[1:])]
    return rows


def test_outputs_agree_with_each_other(tmp_path):
    out = tmp_path / "sine"
    proc = run("--scenario", "sine", "--duration", "3", "--out", out)
    rows = read_trace(out / "trace.csv")
    summary = json.loads((out / "summary.json").read_text())
    assert len(rows) == 3000 == summary["ticks"]
    assert summary["scenario"] == "sine" and summary["mode"] == "adaptive"
    # recompute the metrics from the trace: RMS and max |v - vd| for t >= 1 s
    err = [r[3] - r[1] for r in rows if r[0] >= 1.0 - 1e-9]
    rms = math.sqrt(sum(e * e for e in err) / len(err))
    m = summary["metrics"]
    assert m["window_samples"] == len(err) == 2000
    assert rms == pytest.approx(m["rms_err_m_per_s"], rel=1e-6)
    assert max(abs(e) for e in err) == pytest.approx(m["max_err_m_per_s"], rel=1e-6)
    assert max(abs(r[4]) for r in rows) == pytest.approx(m["max_abs_u_n"], rel=1e-6)
    assert rows[-1][9] == pytest.approx(m["alpha_hat_final"], rel=1e-6)
    # the desired trajectory is the paper's: vd = 10 sin(10 t), vd_dot = 100 cos(10 t)
    for r in rows[::250]:
        assert r[1] == pytest.approx(10 * math.sin(10 * r[0]), abs=1e-6)
        assert r[2] == pytest.approx(100 * math.cos(10 * r[0]), abs=1e-4)
    assert f"{m['rms_err_m_per_s']:.6f}" in proc.stdout


def test_same_seed_gives_identical_files_and_another_seed_does_not(tmp_path):
    args = ["--duration", "1", "--set", "sensor.noise=0.01"]
    run(*args, "--seed", 7, "--out", tmp_path / "a")
    run(*args, "--seed", 7, "--out", tmp_path / "b")
    run(*args, "--seed", 8, "--out", tmp_path / "c")
    a = (tmp_path / "a" / "trace.csv").read_bytes()
    assert a == (tmp_path / "b" / "trace.csv").read_bytes()
    assert a != (tmp_path / "c" / "trace.csv").read_bytes()


def test_decimate_rate_and_substeps(tmp_path):
    run("--duration", "1", "--rate", "2000", "--substeps", "4", "--decimate", "10",
        "--out", tmp_path / "d")
    rows = read_trace(tmp_path / "d" / "trace.csv")
    assert len(rows) == 200
    assert rows[1][0] == pytest.approx(10 / 2000)
    s = json.loads((tmp_path / "d" / "summary.json").read_text())
    assert s["rate_hz"] == pytest.approx(2000) and s["substeps"] == 4
    assert s["params"]["dt"] == pytest.approx(0.0005)


def test_set_bare_name_sets_firmware_and_plant_but_plant_prefix_only_plant(tmp_path):
    run("--duration", "0.1", "--set", "sigma0=120", "--set", "plant.sigma1=12",
        "--out", tmp_path / "p")
    p = json.loads((tmp_path / "p" / "summary.json").read_text())["params"]
    assert p["sigma0"] == 120 and p["plant.sigma0"] == 120
    assert p["sigma1"] == 10 and p["plant.sigma1"] == 12


def test_file_scenario_follows_the_csv(tmp_path):
    traj = tmp_path / "traj.csv"
    traj.write_text("t,vd\n0,0\n1,2\n2,2\n")
    run("--scenario", f"file:{traj}", "--duration", "2", "--out", tmp_path / "f")
    rows = read_trace(tmp_path / "f" / "trace.csv")
    by_t = {round(r[0], 3): r for r in rows}
    assert by_t[0.5][1] == pytest.approx(1.0)       # interpolated
    assert by_t[0.5][2] == pytest.approx(2.0)       # slope of the segment
    assert by_t[1.5][1] == pytest.approx(2.0) and by_t[1.5][2] == pytest.approx(0.0)
    assert abs(by_t[1.999][3] - 2.0) < 0.05         # and the drive follows it


def test_modes_square_and_step_run(tmp_path):
    for scen in ["square", "step"]:
        for mode in ["adaptive", "viscous", "none", "robust"]:
            out = tmp_path / f"{scen}-{mode}"
            run("--scenario", scen, "--mode", mode, "--duration", "2", "--out", out)
            s = json.loads((out / "summary.json").read_text())
            assert s["mode"] == mode
            assert s["counters"]["diverged"] == 0
