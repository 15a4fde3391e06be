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
HEADER = "t,vd,vd_dot,v,u,z,zhat,vhat,alpha,ahat,x_m"


def run(*args, check=True, paper=True):
    """epac-sil with args; paper=True puts --paper first (the paper's
    idealised drive, which the paper's scenarios need; later options still
    override it)."""
    pre = ["--paper"] if paper else []
    proc = subprocess.run([str(SIL), *pre, *map(str, args)], capture_output=True, text=True)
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
                 "plant.sigma0", "plant.delta", "plant.ripple", "plant.ripple_period",
                 "plant.load", "plant.travel", "sensor.res", "sensor.noise", "act.force_max",
                 "act.tau"]:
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
    (["--set", "plant.delta=0"], "'delta': plant.delta = 0 [-] (plant Stribeck exponent"),
    (["--set", "plant.delta=10.5"], "(0, 10]"),
    (["--set", "plant.ripple=-1"], "'ripple_n': plant.ripple = -1 [N]"),
    (["--set", "plant.ripple_period=0"], "'ripple_period_m': plant.ripple_period = 0 [m]"),
    (["--set", "plant.travel=-0.1"], "'travel_m': plant.travel = -0.1 [m]"),
    (["--set", "plant.ripple=1000", "--set", "plant.ripple_period=1e-6"], "too stiff"),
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
    """The rows of a trace.csv as dicts of floats, by column name."""
    with open(path, newline="") as f:
        assert f.readline().rstrip("\n") == HEADER
        f.seek(0)
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]


def test_outputs_agree_with_each_other(tmp_path):
    out = tmp_path / "sine"
    proc = run("--scenario", "sine", "--duration", "3", "--out", out)
    rows = read_trace(out / "trace.csv")
    summary = json.loads((out / "summary.json").read_text())
    assert len(rows) == 3000 == summary["ticks"]
    assert summary["scenario"] == "sine" and summary["mode"] == "adaptive"
    # recompute the metrics from the trace: RMS and max |v - vd| for t >= 1 s
    err = [r["v"] - r["vd"] for r in rows if r["t"] >= 1.0 - 1e-9]
    rms = math.sqrt(sum(e * e for e in err) / len(err))
    m = summary["metrics"]
    assert m["window_samples"] == len(err) == 2000
    assert rms == pytest.approx(m["rms_err_m_per_s"], rel=1e-6)
    assert max(abs(e) for e in err) == pytest.approx(m["max_err_m_per_s"], rel=1e-6)
    assert max(abs(r["u"]) for r in rows) == pytest.approx(m["max_abs_u_n"], rel=1e-6)
    assert rows[-1]["ahat"] == pytest.approx(m["alpha_hat_final"], rel=1e-6)
    # the desired trajectory is the paper's: vd = 10 sin(10 t), vd_dot = 100 cos(10 t)
    for r in rows[::250]:
        assert r["vd"] == pytest.approx(10 * math.sin(10 * r["t"]), abs=1e-6)
        assert r["vd_dot"] == pytest.approx(100 * math.cos(10 * r["t"]), abs=1e-4)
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
    assert rows[1]["t"] == pytest.approx(10 / 2000)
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
    by_t = {round(r["t"], 3): r for r in rows}
    assert by_t[0.5]["vd"] == pytest.approx(1.0)       # interpolated
    assert by_t[0.5]["vd_dot"] == pytest.approx(2.0)   # slope of the segment
    assert by_t[1.5]["vd"] == pytest.approx(2.0) and by_t[1.5]["vd_dot"] == pytest.approx(0.0)
    assert abs(by_t[1.999]["v"] - 2.0) < 0.05          # and the drive follows it


def test_force_mode_follows_the_force_scenario(tmp_path):
    """--mode force --scenario force:PATH: the in-process master streams the
    CSV's force (linear between rows) as SetForce; the drive applies it
    within the force limit (force_max 5 N here), reports it as u and a
    set-point in use of 0, and the bus carries one SetForce per tick and no
    SetVelocity.  Over --bus none the harness calls epac_drive_set_force."""
    ramp = tmp_path / "ramp.csv"
    ramp.write_text("t,f\n0,0\n1,4\n2,-4\n2.5,-8\n3,0\n")
    for bus in ["inproc", "none"]:
        out = tmp_path / bus
        run("--mode", "force", "--scenario", f"force:{ramp}", "--duration", "3",
            "--set", "force_max=5", "--bus", bus, "--out", out, paper=False)
        s = json.loads((out / "summary.json").read_text())
        assert s["mode"] == "force" and s["outcome"]["report_mismatch_ticks"] == 0
        assert s["drive"]["final_state"] == "OperationEnabled" and s["drive"]["rx_rejected"] == 0
        by_t = {round(r["t"], 3): r for r in read_trace(out / "trace.csv")}
        assert by_t[0.5]["u"] == pytest.approx(2.0, abs=1e-5)
        assert by_t[1.5]["u"] == pytest.approx(0.0, abs=1e-5)
        assert by_t[1.75]["u"] == pytest.approx(-2.0, abs=1e-5)
        assert by_t[2.4]["u"] == pytest.approx(-5.0)            # the force limit
        assert all(r["vd"] == 0.0 and r["vd_dot"] == 0.0 for r in by_t.values())
        assert s["counters"]["saturations"] > 0
    frames = (tmp_path / "inproc" / "bus.log").read_text().split()
    assert sum(1 for w in frames if w.startswith("031#")) == 3000    # SetForce, node 1
    assert not any(w.startswith("021#") for w in frames)              # no SetVelocity


@pytest.mark.parametrize("content, args, needle", [
    ("t,f\n0,1\n", ["--mode", "pi"], "needs --mode force"),
    (None, ["--mode", "force"], "--mode force takes a force set-point"),
    ("t,f\n0,1,2\n", ["--mode", "force"], "expected 2 columns (t,f), found 3"),
    ("t,f\n0,abc\n", ["--mode", "force"], "bad number in column 2"),
    ("t,f\n0,1\n0,2\n", ["--mode", "force"], "not greater than the previous"),
    ("t,f\n", ["--mode", "force"], "no data rows"),
    ("0,1\n", ["--mode", "force"], "expected a header line (t,f)"),
    ("t,f\n0,2e6\n", ["--mode", "force"], "beyond the SetForce range"),
    ("", ["--mode", "force", "--scenario", "force:"], "missing path"),
    ("", ["--mode", "force", "--scenario", "force:/nonexistent/f.csv"], "cannot open"),
])
def test_bad_force_scenarios_are_usage_errors(tmp_path, content, args, needle):
    path = tmp_path / "f.csv"
    extra = []
    if content is not None and "--scenario" not in args:
        path.write_text(content)
        extra = ["--scenario", f"force:{path}"]
    proc = run(*args, *extra, "--duration", "0.1", "--out", tmp_path / "o", check=False)
    assert proc.returncode == 2, proc.stderr
    assert needle in proc.stderr, proc.stderr
    assert not (tmp_path / "o" / "trace.csv").exists()


def test_modes_square_and_step_run(tmp_path):
    for scen in ["square", "step"]:
        for mode in ["adaptive", "viscous", "none", "robust", "pi"]:
            out = tmp_path / f"{scen}-{mode}"
            run("--scenario", scen, "--mode", mode, "--duration", "2", "--out", out)
            s = json.loads((out / "summary.json").read_text())
            assert s["mode"] == mode
            assert s["counters"]["diverged"] == 0


# ---- defects found by trying (each failed before its fix) ---------------

def expect_config_error(*args, needle):
    proc = run(*args, check=False)
    assert proc.returncode == 2, (args, proc.returncode, proc.stdout, proc.stderr)
    assert needle in proc.stderr, (args, proc.stderr)
    return proc


@pytest.mark.parametrize("setting, needle", [
    ("heartbeat_ms=5", "heartbeat_ms"),        # was "invalid firmware parameter 'drive setting'"
    ("heartbeat_ms=20000", "heartbeat_ms"),    # the CLI took up to 60000, the drive 10000
    ("heartbeat_ms=0", "heartbeat_ms"),
    ("watchdog_ms=60001", "watchdog_ms"),
    ("watchdog_ms=1.5", "watchdog_ms"),
    ("telemetry_hz=1e-40", "telemetry_hz"),    # was accepted: telemetry silently off
    ("telemetry_hz=2e-7", "telemetry_hz"),     # was accepted: UB in the tick-count cast
    ("telemetry_hz=2000", "telemetry_hz"),     # more than one sample per period
    ("node_id=63", "node_id"),
])
def test_drive_settings_have_one_range_named_in_the_message(tmp_path, setting, needle):
    expect_config_error("--duration", "0.1", "--set", setting, "--out", tmp_path / "o",
                        needle=needle)
    assert not (tmp_path / "o" / "trace.csv").exists()


@pytest.mark.parametrize("setting, needle", [
    ("gamma=1e6", "'gamma': unstable"),        # ran to RMS 33 m/s, exit 0
    ("sigma1=1e4", "'dt': unstable"),          # RMS 2161 m/s, exit 0
    ("m=1e-3", "'dt': unstable"),              # RMS 8.9e14 m/s, exit 0
    ("sigma0=1e38", "range of sigma0"),        # 1999 NaN rows, exit 0
    ("plant.m=1e-30", "too stiff for the RK4 step"),  # NaN rows, exit 0
])
def test_diverging_combinations_are_refused(tmp_path, setting, needle):
    expect_config_error("--duration", "2", "--set", setting, "--out", tmp_path / "o",
                        needle=needle)


@pytest.mark.parametrize("scenario, needle", [
    ("sine:100:1", "|v_d| reaches 100 m/s"),     # was sent anyway, refused frame by frame
    ("sine:1:1e6", "|v_d'| reaches 1e+06"),
    ("square:81:2", "|v_d| reaches 81 m/s"),
])
def test_scenarios_outside_the_protocol_are_refused_up_front(tmp_path, scenario, needle):
    expect_config_error("--scenario", scenario, "--duration", "1", "--out", tmp_path / "o",
                        needle=needle)


def test_scenario_beyond_v_max_is_refused(tmp_path):
    expect_config_error("--scenario", "sine:15:1", "--set", "v_max=12", "--duration", "1",
                        "--out", tmp_path / "o", needle="beyond the drive's limit 12 m/s")


def test_a_faulted_batch_run_exits_3_with_the_reason(tmp_path):
    # a master at 5 Hz feeds a 100 ms watchdog too slowly: Fault(Watchdog)
    out = tmp_path / "f"
    proc = run("--duration", "1", "--master-rate", "5", "--out", out, check=False)
    assert proc.returncode == 3, proc.stderr
    assert "Watchdog" in proc.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["outcome"]["status"] == "fault"
    assert "Watchdog" in s["outcome"]["reason"]
    assert s["outcome"]["first_fault_t_s"] == pytest.approx(0.1, abs=2e-3)
    assert s["drive"]["final_state"] == "Fault"
    # the outputs are complete: every tick is in the trace
    assert len(read_trace(out / "trace.csv")) == s["ticks"] == 1000
    assert (out / "bus.log").stat().st_size > 0


def test_an_ok_run_says_so(tmp_path):
    run("--duration", "0.2", "--out", tmp_path / "ok")
    s = json.loads((tmp_path / "ok" / "summary.json").read_text())
    assert s["outcome"] == {"status": "ok", "reason": "", "first_fault_t_s": None,
                            "report_mismatch_ticks": 0}
    assert s["plant"] == {"end_stop_hits": 0, "first_end_stop_t_s": None}


# ---- the plant's position and its end stops -----------------------------------------

def test_trace_x_m_is_the_plants_position(tmp_path):
    run("--scenario", "sine", "--duration", "2", "--out", tmp_path / "x")
    rows = read_trace(tmp_path / "x" / "trace.csv")
    assert rows[0]["x_m"] == 0.0
    # x is the integral of v (trapezoids over 1 ms), and once the sine
    # 10 sin(10 t) is tracked (after the start's transient) it moves as
    # -cos(10 t) does
    for a, b in zip(rows, rows[1:]):
        assert b["x_m"] - a["x_m"] == pytest.approx(0.5e-3 * (a["v"] + b["v"]), abs=1e-5)
    r0 = rows[500]
    for r in rows[600::100]:
        assert r["x_m"] - r0["x_m"] == pytest.approx(
            math.cos(10 * r0["t"]) - math.cos(10 * r["t"]), abs=0.02)   # |v - vd| < 0.07


def test_an_end_stop_hit_exits_3_and_is_counted(tmp_path):
    # the sine's x = 1 - cos(10 t) reaches +0.5 at t = pi/30 s
    out = tmp_path / "hit"
    proc = run("--scenario", "sine", "--duration", "1", "--set", "plant.travel=0.5",
               "--out", out, check=False)
    assert proc.returncode == 3, proc.stderr
    assert "end stop hit" in proc.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["outcome"]["status"] == "fault" and "end stop hit" in s["outcome"]["reason"]
    assert s["params"]["plant.travel"] == 0.5
    hits = s["plant"]["end_stop_hits"]
    assert s["plant"]["first_end_stop_t_s"] == pytest.approx(math.pi / 30, abs=2e-3)
    rows = read_trace(out / "trace.csv")
    assert len(rows) == s["ticks"] == 1000          # the outputs are complete
    x = [r["x_m"] for r in rows]
    assert max(x) == 0.5 and min(x) >= -0.5          # never beyond a stop, exactly on it
    # every contact the 1 kHz trace shows is a hit (the plant counts per substep)
    entries = sum(1 for a, b in zip(x, x[1:]) if abs(b) == 0.5 and abs(a) != 0.5)
    assert 1 <= entries <= hits
    for a, b in zip(rows, rows[1:]):
        if a["x_m"] == 0.5 and b["x_m"] == 0.5:
            assert a["v"] == 0.0                      # at rest while held


def test_stops_that_are_never_reached_change_nothing(tmp_path):
    run("--scenario", "sine", "--duration", "1", "--out", tmp_path / "a")
    run("--scenario", "sine", "--duration", "1", "--set", "plant.travel=3",
        "--out", tmp_path / "b")
    assert (tmp_path / "a" / "trace.csv").read_bytes() == (tmp_path / "b" / "trace.csv").read_bytes()
    s = json.loads((tmp_path / "b" / "summary.json").read_text())
    assert s["outcome"]["status"] == "ok" and s["plant"]["end_stop_hits"] == 0


@pytest.mark.parametrize("args, needle", [
    (["--seed", " -5"], "--seed"),              # wrapped to 18446744073709551611
    (["--seed=-5"], "--seed"),
    (["--seed", "+5"], "--seed"),
    (["--set", "force_max=1e-50"], "underflows to 0 in float32"),  # meant "no limit"
    (["--set", "force_max=1e-4"], "force_max"),  # below the smallest limit, 1e-3 N
    (["--decimate", "1e6.5"], "--decimate"),
    (["--decimate", "1000001"], "--decimate"),
])
def test_cli_edge_cases(tmp_path, args, needle):
    expect_config_error("--duration", "0.1", *args, "--out", tmp_path / "o", needle=needle)


def test_decimate_as_the_help_writes_it(tmp_path):
    # the help says [1, 1e6]; 1e6 was refused
    run("--duration", "0.01", "--decimate", "1e6", "--out", tmp_path / "d")
    assert len(read_trace(tmp_path / "d" / "trace.csv")) == 1


def test_nul_byte_in_a_scenario_file_is_an_error_naming_the_line(tmp_path):
    traj = tmp_path / "nul.csv"
    traj.write_bytes(b"t,vd\n0,0\n1,2\x00,7\n2,2\n")   # the NUL used to drop ",7"
    proc = expect_config_error("--scenario", f"file:{traj}", "--duration", "1",
                               "--out", tmp_path / "o", needle="NUL byte")
    assert f"{traj}:3" in proc.stderr


def _limit_file_size(limit_bytes):
    import resource
    import signal as sig

    def pre():
        sig.signal(sig.SIGXFSZ, sig.SIG_IGN)   # a write past the limit fails with EFBIG
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))
    return pre


def test_disk_full_leaves_no_partial_outputs(tmp_path):
    out = tmp_path / "full"
    out.mkdir()
    (out / "trace.csv").write_text("an old run's trace\n")
    proc = subprocess.run([str(SIL), "--paper", "--duration", "3", "--out", str(out)],
                          capture_output=True, text=True, preexec_fn=_limit_file_size(64 * 1024))
    assert proc.returncode == 1, proc.stderr
    assert "no outputs were left" in proc.stderr
    assert sorted(p.name for p in out.iterdir()) == []


def test_unwritable_summary_leaves_no_partial_outputs(tmp_path):
    out = tmp_path / "ro"
    out.mkdir()
    (out / "summary.json.partial").mkdir()    # fopen of the summary fails
    proc = run("--duration", "0.2", "--out", out, check=False)
    assert proc.returncode == 1, proc.stderr
    assert "summary.json" in proc.stderr
    left = sorted(p.name for p in out.iterdir())
    assert left == ["summary.json.partial"], left   # only the obstacle itself


# ---- a flashed drive's defaults are safe -----------------------

def test_without_paper_the_drive_has_safe_limits(tmp_path):
    # the paper's 10 m/s sine is beyond the default 2 m/s limit: refused, with the way out
    proc = run("--duration", "0.1", "--out", tmp_path / "o", check=False, paper=False)
    assert proc.returncode == 2 and "--paper" in proc.stderr, proc.stderr
    run("--scenario", "sine:1:5", "--duration", "0.5", "--out", tmp_path / "s", paper=False)
    p = json.loads((tmp_path / "s" / "summary.json").read_text())["params"]
    assert p["force_max"] == 500 and p["v_max"] == 2
    run("--scenario", "sine:1:5", "--duration", "0.5", "--out", tmp_path / "p")
    p = json.loads((tmp_path / "p" / "summary.json").read_text())["params"]
    assert p["force_max"] == 0 and p["v_max"] == 0


def test_the_model_monitor_is_counted(tmp_path):
    """summary.json's counters.model_bad_ticks counts the ticks whose status
    had the robust mode's model monitor set: most of a run on a plant 3x
    heavier than the model with 3x its friction, none on the model's own."""
    heavy = [a for p, v in (("m", 30), ("sigma0", 300), ("sigma1", 30), ("sigma2", 1.2),
                            ("fc", 150), ("fs", 600)) for a in ("--set", f"plant.{p}={v}")]
    run("--mode", "robust", "--scenario", "sine:1:5", "--duration", "2", "--set", "ki=8e4",
        *heavy, "--out", tmp_path / "heavy")
    run("--mode", "robust", "--scenario", "sine:1:5", "--duration", "2", "--set", "ki=8e4",
        "--out", tmp_path / "own")
    bad = json.loads((tmp_path / "heavy" / "summary.json").read_text())
    own = json.loads((tmp_path / "own" / "summary.json").read_text())
    assert bad["counters"]["model_bad_ticks"] > bad["ticks"] // 2
    assert own["counters"]["model_bad_ticks"] == 0
