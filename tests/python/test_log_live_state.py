"""A live log that ends with a Disable: a master enables the live SIL's drive over
socketcand, streams a sine and ends with a Disable while the axis moves;
the plant coasts away from v_d.  epac-log's enabled-only tracking RMS of the
SIL's bus.log must agree with the SIL's own summary.json over the same
enabled span, and so must that of the same log as an older drive would
have written it (no TelemetryD, heartbeats only every 100 ms: the states
from the Command frames).  The heartbeat fallback on that log counts the
coasting samples: the defect, kept in view.

Robust on a loaded machine, without wall-clock dependence:

* the master is paced by the drive's own clock: it answers each burst of
  telemetry with one SetVelocity for the drive time of the latest sample
  (the TelemetryA Seq counter unwrapped, one sample per 1/TELEMETRY_HZ of
  drive time; the socketcand server stamps frames with the wall clock, as
  socketcand does), so a stalled master only makes the drive hold its
  set-point (the watchdog is off);
* the SIL leaves the 0.2 s after each stall of its own (>= 5 missed ticks)
  out of its metrics; the stalls are exactly where trace.csv (a row per
  executed tick) jumps, so epac-log gets the same intervals (--exclude);
* the oracle of the test is recomputed from the SIL's trace.csv and checked
  to reproduce summary.json to the last digit before it is used.

Tolerance of the RMS against summary.json: 5 % (the 100 Hz telemetry
samples the 1 kHz loop's error, smooth here: test_log_vs_sil.py's figure),
plus exactly the difference that sampling the SIL's own trace at the
telemetry instants makes (a master stall ends in a step of v_d whose 10 ms
transient 100 Hz samples badly; the trace measures how badly).  The exact
checks come first: the samples epac-log counts are the telemetry instants
inside the SIL's enabled span, and its RMS is the trace's at those instants
(to the wire's resolution)."""
import json
import math
import signal
import subprocess
import time
from pathlib import Path

import can
import cantools
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
SIL = ROOT / "build" / "bin" / "epac-sil"
EPAC_LOG = ROOT / ".venv" / "bin" / "epac-log"
DBC = cantools.database.load_file(str(ROOT / "firmware" / "protocol" / "epac.dbc"))
NODE = 3
BY_CMD = {m.frame_id & 0x1F: m for m in DBC.messages if (m.frame_id >> 5) == 1}
ENABLE, DISABLE = 1, 2

AMP, OMEGA = 1.0, 3.0          # v_d = AMP sin(OMEGA tau) [m/s], tau after the Enable [s]
T_DISABLE = 2.75 * math.pi / OMEGA  # 2.88 s: the axis at 0.7 m/s and v_d falling at
                                    # 2.1 m/s^2 (the drive holds that slope 0.1 s)
COAST_S = 0.5                  # drive time logged after the Disable [s]
TELEMETRY_HZ = 100.0           # the drive's default telemetry rate [Hz]
RTF = 0.25                     # simulated s per wall s: a quarter speed, so that the SIL
                               # stalls (and leaves 0.2 s out) only after 20 ms of wall time
MIN_SAMPLES = 20               # enabled samples left after the SIL's stalls, at least
WALL_LIMIT_S = 120.0           # only for a run that hangs
STALL_GAP_S = 0.0055           # a trace row this long after the last: >= 5 missed ticks
REL_TOL = 0.05                 # 100 Hz samples of the 1 kHz loop's smooth error
WIRE_REL = 2e-3                # V float32, Vd in 1e-5 m/s steps, against |e| ~ 0.01 m/s


def fid(name):
    return (NODE << 5) | (DBC.get_message_by_name(name).frame_id & 0x1F)


def encode(name, **signals):
    return can.Message(arbitration_id=fid(name), is_extended_id=False,
                       data=DBC.get_message_by_name(name).encode(signals))


def decode(m):
    if m.is_extended_id or m.is_error_frame or (m.arbitration_id >> 5) != NODE:
        return None, None
    msg = BY_CMD.get(m.arbitration_id & 0x1F)
    if msg is None or len(m.data) < msg.length:
        return None, None
    return msg.name, msg.decode(bytes(m.data), decode_choices=False)


class Master:
    """A socketcand master paced by the drive's clock."""

    def __init__(self, port):
        self.bus = can.Bus(interface="socketcand", host="127.0.0.1", port=port,
                           channel="can0", tcp_tune=True)
        self.deadline = time.monotonic() + WALL_LIMIT_S

    def recv(self):
        while True:
            assert time.monotonic() < self.deadline, "the live run hangs"
            m = self.bus.recv(timeout=1.0)
            if m is not None:
                return m

    def until(self, pred):
        while True:
            m = self.recv()
            name, sig = decode(m)
            if name and pred(name, sig):
                return m, sig

    def run(self):
        """Watchdog off, Enable, the sine on the drive's clock, Disable at
        T_DISABLE, then COAST_S of drive time. Returns the drive times of
        the first enabled sample and of the Disable."""
        self.until(lambda n, s: n == "Heartbeat" and s["State"] == 0)
        pid = DBC.get_message_by_name("ParamWrite").get_signal_by_name("ParamId") \
            .conversion.choice_to_number("watchdog_ms")
        self.bus.send(encode("ParamWrite", ParamId=pid, Value=0.0))
        _, resp = self.until(lambda n, s: n == "ParamResponse" and s["ParamId"] == pid)
        assert resp["Status"] == 0, resp
        self.bus.send(encode("Command", Command=ENABLE))
        _, sig = self.until(lambda n, s: n == "TelemetryD" and s["State"] == 1)
        seq = {"last": sig["Seq"], "count": 0}       # samples since the Enable's

        def drive_time(s):
            """The drive time [s] of a TelemetryA after the Enable's sample."""
            seq["count"] += (s["Seq"] - seq["last"]) % 256
            seq["last"] = s["Seq"]
            return seq["count"] / TELEMETRY_HZ

        t_on = 0.0
        t_off = None
        while True:
            m = self.recv()
            latest = None
            while m is not None:                   # drain: answer the latest sample only
                name, s = decode(m)
                if name == "TelemetryA":
                    latest = drive_time(s)
                m = self.bus.recv(timeout=0)
            if latest is None:
                continue
            tau = latest - t_on
            if t_off is None:
                if tau >= T_DISABLE:
                    self.bus.send(encode("Command", Command=DISABLE))
                    t_off = latest
                else:
                    self.bus.send(encode("SetVelocity", Vd=AMP * math.sin(OMEGA * tau),
                                         VdDot=AMP * OMEGA * math.cos(OMEGA * tau)))
            elif latest - t_off >= COAST_S:
                return t_on, t_off

    def close(self):
        self.bus.shutdown()


@pytest.fixture(scope="module")
def live_run(tmp_path_factory):
    if not SIL.exists():
        pytest.fail(f"{SIL} missing: run make first")
    out = tmp_path_factory.mktemp("live") / "run"
    proc = subprocess.Popen(
        [str(SIL), "--live", "--paper", "--bus", "socketcand:0", "--node", str(NODE),
         "--rtf", str(RTF), "--timeout", str(WALL_LIMIT_S), "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        assert "live on socketcand:0" in line, line + proc.stderr.read()
        master = Master(int(line.split(" port ")[1].split()[0]))
        try:
            master.run()
        finally:
            master.close()
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=30)
        assert proc.returncode == 0, proc.stderr.read()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return out


def frames(path):
    return list(can.LogReader(str(path)))


def write_log(path, msgs):
    with can.Logger(str(path)) as w:
        for m in msgs:
            w.on_message_received(m)
    return path


def report(log, *args):
    proc = subprocess.run([str(EPAC_LOG), "report", str(log), "--json", "-", "-q",
                           "--time-origin", "zero", *map(str, args)],
                          check=True, capture_output=True, text=True)
    return json.loads(proc.stdout)


def report_text(log, *args):
    return subprocess.run([str(EPAC_LOG), "report", str(log), "-q", "--time-origin", "zero",
                           *map(str, args)], check=True, capture_output=True, text=True).stdout


@pytest.fixture(scope="module")
def oracle(live_run):
    """What the SIL counted, from its trace.csv and the log's Command
    frames, checked against its summary.json."""
    s = json.loads((live_run / "summary.json").read_text())
    m = s["metrics"]
    tr = np.genfromtxt(live_run / "trace.csv", delimiter=",", names=True)
    t, e = tr["t"], tr["v"] - tr["vd"]
    ends = t[1:][np.diff(t) > STALL_GAP_S]              # the SIL's stalls end here
    windows = [(float(a), float(a) + m["edge_window_s"]) for a in ends]
    cmds = [(msg.timestamp, sig["Command"]) for msg in frames(live_run / "bus.log")
            for name, sig in [decode(msg)] if name == "Command"]
    assert [c for _, c in cmds] == [ENABLE, DISABLE], cmds
    slack = 1e-9

    def tick_of(t_frame):
        """The ticks that may have handled a frame logged at t_frame: the
        SIL stamps a frame with the clock of the last tick, and handles it
        in that tick (read just before it) or in the next one (read while
        waiting for it)."""
        k = int(np.searchsorted(t, t_frame - 1e-7))
        return [float(t[i]) for i in (k, k + 1) if i < t.size]

    def window(t_on, t_off):
        def counted(times):
            """The SIL's window: enabled (the Enable's tick on, the
            Disable's tick no longer), t >= t_start, outside the stalls."""
            times = np.asarray(times)
            keep = (times >= max(t_on, m["t_start_s"]) - slack) & (times < t_off - slack)
            for a, b in windows:
                keep &= ~((times >= a - slack) & (times < b - slack))
            return keep
        return counted

    found = []
    for t_on in tick_of(cmds[0][0]):
        for t_off in tick_of(cmds[1][0]):
            keep = window(t_on, t_off)(t)
            if int(np.count_nonzero(keep)) == m["window_samples"] and math.isclose(
                    math.sqrt(np.mean(e[keep] ** 2)), m["rms_err_m_per_s"], rel_tol=1e-6):
                found.append((t_on, t_off))
    # the oracle reproduces the SIL's own count and RMS (either tick where the
    # span's edges are outside the window, t < t_start)
    assert found, (cmds, m)
    t_on, t_off = found[-1]
    return {"summary": s, "t": t, "e": e, "windows": windows, "t_on": t_on, "t_off": t_off,
            "counted": window(t_on, t_off)}


def test_the_enabled_rms_agrees_with_the_sils(live_run, oracle):
    s, m = oracle["summary"], oracle["summary"]["metrics"]
    excl = ",".join(f"{a:.6f}:{b:.6f}" for a, b in oracle["windows"])
    args = ["--t-start", m["t_start_s"]] + (["--exclude", excl] if excl else [])
    r = report(live_run / "bus.log", *args)
    tr = r["tracking"]
    # the telemetry instants the SIL counted, and its trace at them
    a_times = np.array([msg.timestamp for msg in frames(live_run / "bus.log")
                        if decode(msg)[0] == "TelemetryA"])
    at = a_times[oracle["counted"](a_times)]
    idx = np.searchsorted(oracle["t"], at - 1e-7)
    assert np.allclose(oracle["t"][idx], at, atol=1e-6)       # a trace row per sample
    sampled = math.sqrt(np.mean(oracle["e"][idx] ** 2))
    rms, sil = tr["rms_error_m_per_s"], m["rms_err_m_per_s"]
    print(f"live: SIL summary RMS {sil:.6f} m/s over {m['window_samples']} ticks; epac-log "
          f"RMS {rms:.6f} m/s over {tr['samples']} samples (state from "
          f"{tr['state_source']}); the SIL's trace at those samples {sampled:.6f}; "
          f"{len(oracle['windows'])} SIL stalls left out, {s['live']}")
    print(report_text(live_run / "bus.log", *args))
    assert tr["state_source"] == "TelemetryD"
    assert tr["samples"] == at.size and at.size >= MIN_SAMPLES
    assert rms == pytest.approx(sampled, rel=WIRE_REL)
    assert abs(rms - sil) <= (REL_TOL + abs(sampled - sil) / sil) * sil
    # the stretch ends at the Disable, after which the plant coasts away from v_d
    assert tr["stretches"][-1]["end_t_s"] >= oracle["t_off"] - 1e-6
    after = [c for c in r["sample_states"] if c["t_s"] >= oracle["t_off"] - 1e-6]
    assert after and after[0]["name"] == "SwitchOnDisabled"
    coast = report(live_run / "bus.log", "--state", "SwitchOnDisabled", "--t-start",
                   oracle["t_off"], "--t-end", oracle["t_off"] + 0.1)["tracking"]
    print(f"after the Disable: {coast['samples']} samples in 0.1 s, |e| up to "
          f"{coast['max_error_m_per_s']:.3f} m/s")
    assert coast["max_error_m_per_s"] > 0.05


def test_an_older_drives_log_takes_the_states_from_the_command_frames(live_run, oracle,
                                                                      tmp_path):
    """The same frames as a drive of protocol 1 would have sent them: no
    TelemetryD, and a heartbeat every 100 ms only (the heartbeat the drive
    adds at each state change left out). A log of another master, without
    its Command frames, falls back to the heartbeats: the defect."""
    m = oracle["summary"]["metrics"]
    excl = ",".join(f"{a:.6f}:{b:.6f}" for a, b in oracle["windows"])
    args = ["--t-start", m["t_start_s"]] + (["--exclude", excl] if excl else [])
    full = report(live_run / "bus.log", *args)["tracking"]
    old, last_state = [], None
    for msg in frames(live_run / "bus.log"):
        name, sig = decode(msg)
        if name == "TelemetryD":
            continue
        if name == "Heartbeat":
            changed = last_state is not None and sig["State"] != last_state
            last_state = sig["State"]
            if changed:
                continue
        old.append(msg)
    p1 = write_log(tmp_path / "protocol1.log", old)
    tr = report(p1, *args)["tracking"]
    assert tr["state_source"] == "Command frames"
    assert tr["samples"] == full["samples"]
    assert tr["rms_error_m_per_s"] == pytest.approx(full["rms_error_m_per_s"], rel=1e-9)
    print(report_text(p1, *args))
    # without the Command frames: the samples between the Disable and the
    # next heartbeat count, with the errors of a coasting plant (compared
    # without --exclude: a SIL stall after the Disable must not hide them)
    bare = write_log(tmp_path / "drive_only.log",
                     [msg for msg in old if decode(msg)[0] != "Command"])
    hb = report(bare, "--t-start", m["t_start_s"])["tracking"]
    cmd = report(p1, "--t-start", m["t_start_s"])["tracking"]
    print(f"protocol-1 log: Command frames RMS {tr['rms_error_m_per_s']:.6f} m/s "
          f"({tr['samples']} samples; {cmd['rms_error_m_per_s']:.6f} m/s, "
          f"{cmd['samples']} samples without --exclude); heartbeat fallback "
          f"{hb['rms_error_m_per_s']:.6f} m/s ({hb['samples']} samples); "
          f"SIL {m['rms_err_m_per_s']:.6f} m/s")
    print(report_text(bare, "--t-start", m["t_start_s"]))
    assert hb["state_source"] == "heartbeat"
    assert hb["samples"] > cmd["samples"]
    assert hb["rms_error_m_per_s"] > 2 * cmd["rms_error_m_per_s"]
