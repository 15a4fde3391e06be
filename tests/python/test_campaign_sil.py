"""epac_tools.sil, the SIL in-process: bit-identical to epac-sil with the
same arguments, errors that name the parameter, one simulation at a time.

"Bit-identical" is checked as the binding documents it: every trace value,
printed as trace.csv prints it (t %.6f, the rest %.9g), is the text of the
same field of epac-sil's trace.csv; summary.json parses to the binding's
summary (so metrics and counters are equal), and its text is the same byte
for byte; the exit status is the same.
"""
import json
import shutil
import subprocess
import threading
from pathlib import Path

import numpy as np
import pytest

from epac_tools import sil

ROOT = Path(__file__).resolve().parents[2]
SIL = ROOT / "build" / "bin" / "epac-sil"

CASES = {
    # the paper's sine over the in-process protocol (epac-sil's default bus)
    "paper-inproc": dict(paper=True),
    "square-viscous-none": dict(scenario="square", mode="viscous", paper=True, bus="none",
                                duration=4),
    # mismatched plant, sensor noise and its seed, a flashed drive's limits
    "noise-mismatch": dict(scenario="sine:1:5", seed=7, bus="none",
                           params={"sensor.noise": 1e-3, "plant.sigma0": 120.0,
                                   "sensor.res": 1e-6}),
    "decimate-rate-lag": dict(scenario="step", rate=2000, decimate=7, duration=3,
                              params={"act.tau": 0.002}),
    "master-rate": dict(paper=True, master_rate=100, duration=3,
                        params={"telemetry_hz": 0}),
    # faults: the drive trips Overspeed; the state goes non-finite
    "fault-overspeed": dict(scenario="sine:1:5", substeps=100, duration=2,
                            params={"plant.m": 1e-3}),
    "fault-nonfinite": dict(paper=True, duration=3, bus="none",
                            params={"k": 900, "plant.m": 2}),
}


@pytest.fixture(scope="module", autouse=True)
def built():
    if not SIL.exists():
        pytest.fail(f"{SIL} is missing: run `make` first (make test does)")
    sil.library_path()   # raises, naming where it looked, when the library is missing


def epac_sil(args, out):
    proc = subprocess.run([str(SIL), *args, "--out", str(out)], capture_output=True,
                          text=True)
    return proc


@pytest.mark.parametrize("name", list(CASES))
def test_binding_equals_epac_sil(name, tmp_path):
    r = sil.run(**CASES[name])
    proc = epac_sil(r["argv"], tmp_path)
    assert proc.returncode == r["exit_status"], proc.stderr
    # trace: every field, printed as trace.csv prints it
    csv = (tmp_path / "trace.csv").read_text().splitlines()
    ours = list(sil.trace_csv_lines(r["trace"]))
    assert csv[0] == "t,vd,vd_dot,v,u,z,zhat,vhat,alpha,ahat,x_m" == ours[0]
    assert len(ours) == len(csv) == len(r["trace"]["t"]) + 1
    for k, (a, b) in enumerate(zip(ours, csv)):
        assert a.split(",") == b.split(","), f"{name}: trace.csv line {k + 1}"
    # summary: parsed equal (metrics, counters, outcome, params), and the same bytes
    text = (tmp_path / "summary.json").read_text()
    assert json.loads(text) == r["summary"]
    assert r["metrics"] == r["summary"]["metrics"] == json.loads(text)["metrics"]
    assert r["counters"] == json.loads(text)["counters"]
    assert text == r["summary_text"]
    assert r["status"] == ("ok" if r["exit_status"] == 0 else "fault")
    if name.startswith("fault"):
        assert r["exit_status"] == sil.EXIT_FAULT and r["reason"]


def test_trace_holds_the_doubles_before_printing():
    r = sil.run(paper=True, bus="none", duration=1)
    t = r["trace"]
    assert set(t) == {"t", "vd", "vd_dot", "v", "u", "z", "zhat", "vhat", "alpha", "ahat", "x_m"}
    assert all(isinstance(v, np.ndarray) and v.dtype == np.float64 and v.flags.c_contiguous
               for v in t.values())
    assert len(t["t"]) == 1000
    np.testing.assert_array_equal(t["t"], np.arange(1000) * 1e-3)
    np.testing.assert_array_equal(t["vd"], 10 * np.sin(10 * t["t"]))   # not rounded to 9 digits


def test_bus_none_and_inproc_give_the_same_trace():
    a = sil.run(paper=True, duration=2, bus="none")
    b = sil.run(paper=True, duration=2, bus="inproc")
    for k in a["trace"]:
        np.testing.assert_array_equal(a["trace"][k], b["trace"][k])
    assert a["metrics"] == b["metrics"]
    assert "bus" in b["summary"] and "bus" not in a["summary"]
    assert b["summary"]["bus"]["master_sent"] > 0


def test_trace_false_gives_the_same_summary():
    a = sil.run(paper=True, duration=2, bus="none")
    b = sil.run(paper=True, duration=2, bus="none", trace=False)
    assert b["trace"] is None
    assert a["summary_text"] == b["summary_text"]


@pytest.mark.parametrize("kwargs, needle", [
    (dict(params={"nope": 1}), "unknown parameter 'nope'"),
    (dict(params={"plant.sigma0": -5}, paper=True), "plant"),
    (dict(params={"sigma0": -5}, paper=True), "sigma0"),
    (dict(params={"sigma0": float("nan")}, paper=True), "--set sigma0: 'nan' is not a finite"),
    (dict(params={"gamma": 1e6}, paper=True), "'gamma'"),
    (dict(params={"l2": 1.5}, paper=True), "'l2'"),
    (dict(params={"sigma0": True}), "sigma0: expected a number"),
    (dict(params={"sigma0": [1]}), "sigma0: expected a number"),
    (dict(params={"a=b": 1}), "is not a parameter name"),
    (dict(scenario="sine"), "--paper"),                  # 10 m/s on a flashed drive
    (dict(scenario="triangle", paper=True), "scenario 'triangle'"),
    (dict(scenario="file:/nonexistent/x.csv", paper=True), "/nonexistent/x.csv"),
    (dict(mode="fast", paper=True), "--mode: 'fast'"),
    (dict(rate=50, paper=True), "'dt'"),
    (dict(duration=-1, paper=True), "--duration"),
    (dict(seed=-3, paper=True), "--seed"),
    (dict(bus="socketcan:vcan0", paper=True), "bus"),
])
def test_errors_raise_naming_the_parameter(kwargs, needle):
    with pytest.raises(sil.SilConfigError) as exc:
        sil.run(**kwargs)
    assert needle in str(exc.value)
    assert exc.value.status == sil.EXIT_CONFIG
    with pytest.raises(sil.SilConfigError):
        sil.check(**kwargs)


def test_run_argv_refuses_what_only_epac_sil_does():
    for args in (["--live", "--bus", "socketcand:0"], ["--out", "x"], ["--help"]):
        with pytest.raises(sil.SilConfigError, match=args[0]):
            sil.run_argv(args)
    with pytest.raises(sil.SilConfigError, match="NUL"):
        sil.run_argv(["--scenario", "si\0ne"])


def test_one_simulation_at_a_time_per_process():
    """The HAL port is process-global: a second thread is refused, or waits."""
    outcome = {}

    def second(wait):
        try:
            outcome[wait] = sil.run(paper=True, duration=0.1, bus="none", wait=wait)["status"]
        except sil.SilBusyError as exc:
            outcome[wait] = exc

    with sil._acquire(False):          # this thread holds the process's one slot
        t = threading.Thread(target=second, args=(False,))
        t.start()
        t.join()
        waiter = threading.Thread(target=second, args=(True,))
        waiter.start()
        waiter.join(0.5)
        assert waiter.is_alive()       # waiting for the slot
    waiter.join()
    assert isinstance(outcome[False], sil.SilBusyError)
    assert "process-global" in str(outcome[False])
    assert outcome[True] == "ok"


def test_library_location(tmp_path, monkeypatch):
    with pytest.raises(FileNotFoundError, match="nowhere.so"):
        sil.find_library(tmp_path / "nowhere.so")
    copy = tmp_path / "libepacsil.so"
    shutil.copy(sil.library_path(), copy)
    monkeypatch.setenv(sil.LIB_ENV, str(copy))
    assert sil.find_library() == copy


def test_write_run_dir_is_what_epac_log_reads(tmp_path):
    r = sil.run(paper=True, duration=2, bus="none")
    d = sil.write_run_dir(r, tmp_path / "run")
    ref = tmp_path / "ref"
    assert epac_sil(r["argv"], ref).returncode == 0
    assert (d / "trace.csv").read_bytes() == (ref / "trace.csv").read_bytes()
    assert (d / "summary.json").read_bytes() == (ref / "summary.json").read_bytes()
