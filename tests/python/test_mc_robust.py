"""The Monte Carlo command (tools/mc-robust -> epac_tools.mc -> build/bin/epac-mc):
same numbers in one or two shards, the CSV, the summary and the figure, the
check, bad input (exit 2).  Short runs (2 s of the sine) on a few plants."""
import csv
import json
import subprocess
from pathlib import Path

import pytest

from epac_tools import mc

ROOT = Path(__file__).resolve().parents[2]
MC_BIN = ROOT / "build" / "bin" / "epac-mc"
SHORT = ["--", "--duration", "2"]


@pytest.fixture(scope="module", autouse=True)
def binary():
    if not MC_BIN.exists():
        pytest.fail(f"{MC_BIN} is missing: run `make` first (make test does)")


def test_one_or_two_shards_same_rows(tmp_path, capsys):
    out1 = tmp_path / "one"
    out2 = tmp_path / "two"
    assert mc.run(["--runs", "5", "--jobs", "1", "--out", str(out1), *SHORT]) == 0
    assert mc.run(["--runs", "5", "--jobs", "2", "--out", str(out2), *SHORT]) == 0
    text = capsys.readouterr().out
    assert "adaptive" in text and "robust" in text and "rms p95" in text
    rows1 = list(csv.DictReader(open(out1 / "runs.csv")))
    rows2 = list(csv.DictReader(open(out2 / "runs.csv")))
    assert len(rows1) == 10        # 5 plants x 2 modes
    key = lambda r: (r["mode"], int(r["index"]))
    assert sorted(rows1, key=key) == sorted(rows2, key=key)
    assert tuple(rows1[0].keys()) == mc.COLUMNS
    # every plant was run in both modes, with the same factors
    by_index = {}
    for r in rows1:
        by_index.setdefault(int(r["index"]), set()).add(
            (r["m"], r["sigma0"], r["sigma1"], r["sigma2"], r["fc"], r["fs"]))
    assert sorted(by_index) == [0, 1, 2, 3, 4]
    assert all(len(v) == 1 for v in by_index.values())
    for r in rows1:
        for k in ("m", "sigma0", "sigma1", "sigma2", "fc", "fs"):
            assert 0.7 <= float(r[k]) <= 1.3
    summary = json.loads((out1 / "summary.json").read_text())
    rob = summary["modes"]["robust"]
    assert rob["runs"] == 5
    assert rob["runs_out_of_bounds"] == 0 and rob["runs_diverged"] == 0
    assert rob["rms_max_m_per_s"] < summary["modes"]["adaptive"]["rms_median_m_per_s"]
    png = out1 / "mc-cdf.png"
    assert png.exists() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the shard files are merged away
    assert not list(out2.glob("shard-*.csv"))


def test_check_passes_and_fails(tmp_path):
    ok = mc.run(["--runs", "3", "--out", str(tmp_path / "a"), "--check", "--no-plot", *SHORT])
    assert ok == 0
    # the robust mode told the wrong sensor type misses the goal: check fails
    bad = mc.run(["--runs", "3", "--out", str(tmp_path / "b"), "--check", "--no-plot",
                  "--", "--duration", "2", "--set", "rob_vel_avg=0"])
    assert bad == 1


@pytest.mark.parametrize("args, needle", [
    (["--runs", "0"], "--runs"),
    (["--jobs", "3"], "--jobs"),
    (["--seed", "-1"], "--seed"),
    (["--epac-mc", "/nonexistent/epac-mc"], "missing"),
    (["--runs", "2", "--", "--set", "nope=1"], "unknown parameter 'nope'"),
    (["--runs", "2", "--", "--mode", "fast"], "--mode"),
    (["--runs", "2", "--", "--spread", "2"], "--spread"),
])
def test_bad_input_exit_2(tmp_path, capsys, args, needle):
    assert mc.run(["--out", str(tmp_path), *args]) == 2
    assert needle in capsys.readouterr().err


def test_epac_mc_binary_help_and_errors():
    proc = subprocess.run([str(MC_BIN), "--help"], capture_output=True, text=True)
    assert proc.returncode == 0 and "--runs" in proc.stdout and "nearest-rank" in proc.stdout
    for args in (["--runs", "x"], ["--scenario", "triangle"], ["--set", "plant.m=0"],
                 ["--bogus", "1"], ["--runs"],
                 # numbers as epac-sil takes them (one parser): no leading blank
                 ["--spread", " 0.3"], ["--noise", "\t1e-3"], ["--set", "plant.m= 10"]):
        proc = subprocess.run([str(MC_BIN), *args], capture_output=True, text=True)
        assert proc.returncode == 2, args
        assert "error" in proc.stderr


def test_wrapper_script_runs(tmp_path):
    proc = subprocess.run([str(ROOT / "tools" / "mc-robust"), "--runs", "1", "--jobs", "1",
                           "--no-plot", "--out", str(tmp_path), "--", "--duration", "1.5"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert "mc-robust: 1 plants" in proc.stdout
