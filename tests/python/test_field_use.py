"""The tools as a field engineer uses them: a live SIL drive (its flashed
defaults: v_max 2 m/s, the 100 ms watchdog) served over socketcand, driven
by epac-master and recorded by python-can's own logger; then epac-log on
what they wrote. Each test waits for conditions with deadlines, never for a
fixed time, and judges by the order of events, not by how fast they came."""
import json
import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

import can
import cantools
import pytest

from waiting import wait_until

ROOT = Path(__file__).resolve().parents[2]
SIL = ROOT / "build" / "bin" / "epac-sil"
BIN = ROOT / ".venv" / "bin"
DBC = cantools.database.load_file(str(ROOT / "firmware" / "protocol" / "epac.dbc"))
NODE = 1
WAIT_S = 60.0          # deadline of a wait for something that must happen


class LiveSil:
    def __init__(self, out, *extra):
        self.out = out
        self.proc = subprocess.Popen(
            [str(SIL), "--live", "--bus", "socketcand:0,beacon=off", "--node", str(NODE),
             "--timeout", "300", "--out", str(out), *extra],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = self.proc.stdout.readline()
        assert "live on socketcand:0" in line, line + self.proc.stderr.read()
        self.port = int(line.split(" port ")[1].split()[0])
        self.bus_args = ["-i", "socketcand", "-c", "can0", "--bus-kwargs", "host=127.0.0.1",
                         f"port={self.port}"]

    def master(self, *argv, check=None):
        proc = subprocess.run([str(BIN / "epac-master"), *self.bus_args, *map(str, argv)],
                              capture_output=True, text=True, timeout=300)
        if check is not None:
            assert proc.returncode == check, proc.stdout + proc.stderr + self.state()
        return proc

    def state(self) -> str:
        """The SIL's state, for a failure's message."""
        rc = self.proc.poll()
        if rc is None:
            return "(the SIL is running)"
        out, err = self.proc.communicate()
        return f"(the SIL exited {rc}: {out[-2000:]} {err[-2000:]})"

    def stop(self):
        """SIGTERM, then the summary.json and what the SIL printed."""
        self.proc.send_signal(signal.SIGTERM)
        out, err = self.proc.communicate(timeout=60)
        assert self.proc.returncode == 0, err
        return json.loads((self.out / "summary.json").read_text()), out

    def kill(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.communicate()


@pytest.fixture
def live(tmp_path):
    if not SIL.exists():
        pytest.fail(f"{SIL} missing: run make first")
    sil = LiveSil(tmp_path / "live")
    yield sil
    sil.kill()


def names(path):
    """(timestamp, message name, signals, direction 'T'/'R' or None) of a log's
    frames of NODE, in file order."""
    out = []
    for m in can.LogReader(str(path)):
        if m.is_extended_id or m.arbitration_id >> 5 != NODE:
            continue
        msg = DBC.get_message_by_frame_id((1 << 5) | (m.arbitration_id & 0x1F))
        out.append((m.timestamp, msg.name, msg.decode(m.data, decode_choices=False),
                    None if m.is_rx is None else ("R" if m.is_rx else "T")))
    return out


def first(frames, pred, after=-1.0):
    return next((f for f in frames if f[0] > after and pred(f)), None)


def test_a_wrong_port_is_one_line_and_exit_3():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()                                   # nobody listens there now
    proc = subprocess.run([str(BIN / "epac-master"), "-i", "socketcand", "-c", "can0",
                           "--bus-kwargs", "host=127.0.0.1", f"port={port}", "version",
                           "--timeout", "1"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 3
    assert proc.stdout == ""
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, proc.stderr[:2000]
    assert f"no socketcand server at 127.0.0.1:{port}" in lines[0]
    assert "tried for 1 s" in lines[0]


def test_normal_commands_say_nothing_of_python_cans_socketcand(live):
    for argv in (["version"], ["param", "read", "v_max"], ["port-status"]):
        proc = live.master(*argv, check=0)
        assert proc.stderr == "", proc.stderr
    assert "value 2 m/s" in live.master("param", "read", "v_max").stdout


def test_refusals_name_the_way_out(live):
    # an Enable alone: the note that a stream must follow, with the watchdog's time
    proc = live.master("enable", check=0)
    assert "OperationEnabled" in proc.stdout
    assert "unless a SetVelocity frame comes at least every 100 ms" in proc.stdout
    # ... and it faults on the watchdog: wait for the Fault, then Disable is refused
    assert wait_until(lambda: "Fault" in live.master("monitor", "--no-telemetry",
                                                     "--duration", "0.3").stdout, WAIT_S)
    proc = live.master("disable", check=5)
    assert "refused Disable: state Fault (fault Watchdog); clear it first " \
           f"(epac-master clear --node {NODE})" in proc.stderr
    proc = live.master("param", "write", "k", "50", check=6)
    assert "RefusedInState" in proc.stderr and "clear it first" in proc.stderr
    live.master("clear", check=0)
    # the default 10 m/s sine against v_max 2 m/s: refused before anything moves
    proc = live.master("run", check=2)
    assert "above the drive's v_max = 2 m/s" in proc.stderr
    assert "--scenario sine:1.5:10" in proc.stderr


def test_run_restores_telemetry_hz(live):
    live.master("param", "write", "watchdog_ms", "3000", check=0)  # a loaded machine may stall
    proc = live.master("run", "--scenario", "sine:0.5:5", "--duration", "0.5",
                       "--telemetry-hz", "50", check=0)
    assert "telemetry_hz restored to 100 Hz" in proc.stdout
    assert "value 100 Hz" in live.master("param", "read", "telemetry_hz", check=0).stdout


def test_the_live_summary_counts_faults_and_the_masters_frames(live, tmp_path):
    log = tmp_path / "m.log"
    live.master("enable", "--log", log, check=0)            # then silence: Watchdog
    assert wait_until(lambda: "Fault" in live.master("monitor", "--no-telemetry",
                                                     "--duration", "0.3").stdout, WAIT_S)
    summary, printed = live.stop()
    lv = summary["live"]
    assert lv["fault_events"] == 1
    assert lv["faults"][0]["fault"] == "Watchdog"
    assert "Watchdog" in summary["outcome"]["reason"]
    assert summary["drive"]["final_fault"] == "Watchdog"
    sent = [f for f in names(log) if f[3] == "T"]
    assert sent and lv["master_frames"] >= len(sent)
    assert lv["master_frames"] == summary["bus"]["drive_rx_accepted"] + \
        summary["bus"]["drive_rx_rejected"] + summary["bus"]["drive_rx_ignored"]
    assert f"outside masters sent {lv['master_frames']}" in printed
    assert "fault events   1: Fault (Watchdog) at" in printed or \
        "fault events   1: Stopping (Watchdog) at" in printed


def _check_interleaved(frames):
    """Frames sent and frames answered on one clock: each answer after its
    request, the telemetry among the set-points."""
    t = [f[0] for f in frames]
    assert max(t) - min(t) < 600.0, (min(t), max(t))      # one clock, not two
    write = first(frames, lambda f: f[1] == "ParamWrite")
    resp = first(frames, lambda f: f[1] == "ParamResponse" and f[2]["Op"] == 1)
    assert write and resp and write[0] <= resp[0]
    enable = first(frames, lambda f: f[1] == "Command" and f[2]["Command"] == 1)
    on = first(frames, lambda f: f[1] == "Heartbeat" and f[2]["State"] == 1)
    assert enable and on and enable[0] <= on[0]
    disable = first(frames, lambda f: f[1] == "Command" and f[2]["Command"] == 2)
    off = first(frames, lambda f: f[1] == "Heartbeat" and f[2]["State"] == 0, disable[0])
    assert off is not None
    sv = [f[0] for f in frames if f[1] == "SetVelocity"]
    tele = [f[0] for f in frames if f[1] == "TelemetryA" and sv[0] < f[0] < sv[-1]]
    assert len(tele) >= 10, (len(sv), len(tele))


def test_master_and_logger_logs_interleave_on_one_clock(live, tmp_path):
    master_log, logger_log = tmp_path / "master.log", tmp_path / "logger.log"
    logger = subprocess.Popen([sys.executable, "-m", "can.logger", "-i", "socketcand",
                               "-c", "can0", "--bus-kwargs", "host=127.0.0.1",
                               f"port={live.port}", "tcp_tune=True", "-f", str(logger_log)],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert wait_until(lambda: logger_log.exists() and logger_log.stat().st_size > 0,
                          WAIT_S)
        live.master("param", "write", "watchdog_ms", "3000", "--log", tmp_path / "w.log",
                    check=0)
        live.master("run", "--scenario", "sine:0.5:5", "--duration", "1",
                    "--log", master_log, check=0)
        # the logger has the run's end once it logged the drive's Disable answer
        assert wait_until(lambda: any(f[1] == "Heartbeat" and f[2]["State"] == 0 and any(
            g[1] == "Command" and g[2]["Command"] == 2 for g in names(logger_log)[:i])
            for i, f in enumerate(names(logger_log))), WAIT_S)
    finally:
        logger.send_signal(signal.SIGINT)
        logger.communicate(timeout=60)
    frames = names(tmp_path / "w.log") + names(master_log)
    _check_interleaved(frames)
    assert {f[3] for f in names(master_log)} == {"T", "R"}
    _check_interleaved(names(logger_log))           # the master's frames as the bus carried them
    # epac-log sees one clock: no warning, a duration of seconds
    for log in (master_log, logger_log):
        proc = subprocess.run([str(BIN / "epac-log"), "report", str(log), "--json", "-"],
                              capture_output=True, text=True, check=True)
        rep = json.loads(proc.stdout)
        assert "two clocks" not in proc.stderr
        assert 0.5 < rep["bus"]["duration_s"] < 600.0, rep["bus"]


def test_a_log_on_two_clocks_is_lined_up(tmp_path):
    """A master's log from a server that stamped the drive's frames with the
    simulation's clock: epac-log puts them back among the master's."""
    wall0, sim0 = 1798040000.0, 3.5
    lines = []
    t_sim = sim0
    for k in range(200):                       # drive telemetry every 10 ms, master set-points between
        t_sim += 0.01
        lines.append(f"({t_sim:.6f}) can0 028#{k % 256:02X}00000000000000 R")
        if k % 2 == 0:
            lines.append(f"({wall0 + t_sim + 0.004:.6f}) can0 021#0000000000000000 T")
    path = tmp_path / "two.log"
    path.write_text("\n".join(lines) + "\n")
    from epac_tools import logio
    warned = []
    t = [m.timestamp for m, _ in logio.read_frames(path, warn=lambda *a: warned.append(a))]
    assert len(warned) == 1 and "two clocks" in warned[0][2]
    # file order is time order again, to within the master's own lag
    assert all(b >= a - 0.01 for a, b in zip(t, t[1:]))
    assert t[0] == pytest.approx(wall0 + sim0 + 0.01, abs=0.01)
    tb = [x for b in logio.read_batches(path, warn=lambda *a: None) for x in b.t]
    assert tb == t


def test_another_devices_log_is_an_error(tmp_path):
    import random
    rnd = random.Random(3)
    other = tmp_path / "other.log"
    with open(other, "w") as f:
        for i in range(3000):
            ident = rnd.choice([0x022, 0x028, 0x029, 0x02A, 0x030, 0x123])
            f.write(f"({1700000000 + i * 1e-3:.6f}) can0 {ident:03X}#"
                    f"{bytes(rnd.randrange(256) for _ in range(8)).hex().upper()}\n")
    proc = subprocess.run([str(BIN / "epac-log"), "report", str(other)],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert "another device's traffic on these ids, not an epac drive's log" in proc.stderr
    assert "z_hat" not in proc.stdout
    none = tmp_path / "none.log"
    none.write_text("".join(f"({1700000000 + i * 0.01:.6f}) can0 7FF#0102\n"
                            for i in range(50)))
    for cmd in (["report", str(none)], ["decode", str(none), "--long", str(tmp_path / "x.csv")]):
        proc = subprocess.run([str(BIN / "epac-log"), *cmd], capture_output=True, text=True)
        assert proc.returncode == 2, proc.stderr
        assert "not a log" in proc.stderr


def test_report_takes_a_sil_folder_like_plot(tmp_path):
    out = tmp_path / "run"
    subprocess.run([str(SIL), "--paper", "--duration", "1", "--out", str(out)],
                   check=True, capture_output=True)
    rep = subprocess.run([str(BIN / "epac-log"), "report", str(out), "--json", "-"],
                         capture_output=True, text=True, check=True)
    doc = json.loads(rep.stdout)
    assert doc["source"] == str(out / "bus.log") and doc["tracking"]["samples"] > 0
    subprocess.run([str(BIN / "epac-log"), "plot", str(out), "-o", str(tmp_path / "f")],
                   check=True, capture_output=True)
    bare = tmp_path / "bare"
    subprocess.run([str(SIL), "--paper", "--duration", "0.1", "--bus", "none", "--out",
                    str(bare)], check=True, capture_output=True)
    proc = subprocess.run([str(BIN / "epac-log"), "report", str(bare)],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and "a folder without bus.log" in proc.stderr
