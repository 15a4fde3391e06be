"""The drive end to end over the socketcand backend (runs on any host): the
live SIL (firmware + plant paced to wall time) serves socketcand on
127.0.0.1; python-can's own socketcand client is the master.  Enable,
stream a sine as SetVelocity, read telemetry and heartbeats, then go silent
and see the watchdog trip; the bus.log holds every frame exactly once."""
import csv
import json
import math
import signal
import socket
import subprocess
import threading
import time
from pathlib import Path

import can
import cantools
import pytest

from waiting import wait_until

ROOT = Path(__file__).resolve().parents[2]
SIL = ROOT / "build" / "bin" / "epac-sil"
EPAC_MASTER = ROOT / ".venv" / "bin" / "epac-master"
DBC = cantools.database.load_file(str(ROOT / "firmware" / "protocol" / "epac.dbc"))
NODE = 3
WAIT_S = 30.0   # deadline of a wait for something that must happen (a loaded 2-core machine)


def fid(name):
    """Frame id of message `name` for NODE (the DBC holds node 1's ids)."""
    return (NODE << 5) | (DBC.get_message_by_name(name).frame_id & 0x1F)


def _param_id(name):
    """The ParamId code of a parameter name (the DBC's value table)."""
    sig = DBC.get_message_by_name("ParamWrite").get_signal_by_name("ParamId")
    return sig.conversion.choice_to_number(name)


def send(bus, name, **signals):
    msg = DBC.get_message_by_name(name)
    bus.send(can.Message(arbitration_id=fid(name), is_extended_id=False,
                         data=msg.encode(signals)))


def decode(m):
    if m.is_extended_id or (m.arbitration_id >> 5) != NODE:
        return None, None
    msg = DBC.get_message_by_frame_id((1 << 5) | (m.arbitration_id & 0x1F))
    return msg.name, msg.decode(m.data, decode_choices=False)


@pytest.fixture
def live(tmp_path):
    if not SIL.exists():
        pytest.fail(f"{SIL} missing: run make first")
    out = tmp_path / "live"
    proc = subprocess.Popen(
        [str(SIL), "--live", "--paper", "--bus", "socketcand:0", "--node", str(NODE),
         "--timeout", "60", "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = proc.stdout.readline()
    assert "live on socketcand:0" in line, line + proc.stderr.read()
    port = int(line.split(" port ")[1].split()[0])
    yield proc, port, out
    if proc.poll() is None:
        proc.kill()
        proc.wait()


def test_enable_stream_and_watchdog_over_socketcand(live):
    proc, port, out = live
    bus = can.Bus(interface="socketcand", host="127.0.0.1", port=port, channel="can0")
    seen = []          # every frame this client received
    sent = 0
    try:
        def pump(seconds, until=None):
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                m = bus.recv(timeout=0.01)
                if m is None:
                    continue
                seen.append(m)
                name, sig = decode(m)
                if until and name and until(name, sig):
                    return name, sig
            return None, None

        # the drive is alive and disabled
        name, hb = pump(2.0, lambda n, s: n == "Heartbeat")
        assert name == "Heartbeat" and hb["State"] == 0
        # a watchdog of 1 s: a master that this loaded machine stalls for a
        # few hundred ms must not trip it while it streams (the silence
        # below still must)
        wd_id = _param_id("watchdog_ms")
        send(bus, "ParamWrite", ParamId=wd_id, Value=1000.0); sent += 1
        name, ans = pump(2.0, lambda n, s: n == "ParamResponse" and s["ParamId"] == wd_id)
        assert name == "ParamResponse" and ans["Value"] == 1000.0, ans

        send(bus, "Command", Command=1); sent += 1
        t0 = time.monotonic()
        states = []
        # 3 s of a 0.2 m/s, 2 rad/s sine at 100 Hz, absolute deadlines.  Slow on
        # purpose: if this (shared, noisy) machine stalls the sender, v_d
        # jumps by at most a few mm/s per 10 ms of stall.
        k = 0
        while True:
            t = k * 0.01
            if t >= 3.0:
                break
            send(bus, "SetVelocity", Vd=0.2 * math.sin(2 * t), VdDot=0.4 * math.cos(2 * t))
            sent += 1
            k += 1
            while time.monotonic() < t0 + k * 0.01:
                m = bus.recv(timeout=max(0.0, t0 + k * 0.01 - time.monotonic()))
                if m is not None:
                    seen.append(m)
                    n, s = decode(m)
                    if n == "Heartbeat":
                        states.append(s["State"])
        assert 1 in states, f"never enabled: {states}"
        streamed = len(seen)

        # silence: the watchdog must trip within its 1 s of drive time
        name, hb = pump(3.0, lambda n, s: n == "Heartbeat" and s["State"] == 3)
        assert name == "Heartbeat", "no Fault heartbeat after the master went silent"
        assert hb["FaultCode"] == 1          # Watchdog
    finally:
        bus.shutdown()
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=10)
    assert proc.returncode == 0, proc.stderr.read()

    # telemetry: Seq without gaps while we listened, tracking reasonable
    tele = [decode(m) for m in seen]
    seqs = [s["Seq"] for n, s in tele if n == "TelemetryA"]
    assert len(seqs) > 200
    gaps = sum(((b - a) % 256) - 1 for a, b in zip(seqs, seqs[1:]))
    assert gaps == 0
    # tracking while streaming (after it the watchdog stops the drive); the
    # first 0.5 s are the start-up transient
    during = [decode(m) for m in seen[:streamed]]
    # the samples the drive itself says were OperationEnabled (each
    # sample's TelemetryD follows its TelemetryA with the same Seq)
    errs, pending = [], None
    for n, s in during:
        if n == "TelemetryA":
            pending = (s["Seq"], s["V"] - s["Vd"])
        elif n == "TelemetryD" and pending is not None and s["Seq"] == pending[0]:
            if s["State"] == 1:
                errs.append(pending[1])
            pending = None
    steady = errs[len(errs) // 6:]
    rms = math.sqrt(sum(e * e for e in steady) / len(steady))
    print(f"telemetry samples {len(seqs)}, while streaming {len(errs)}, "
          f"after start-up RMS |V - Vd| {rms:.5f} m/s, max {max(abs(e) for e in steady):.5f}")
    assert len(steady) > 100 and rms < 0.01

    # bus.log: every frame exactly once (ours and the drive's)
    logged = list(can.LogReader(str(out / "bus.log")))
    master_cmds = {m.frame_id & 0x1F for m in DBC.messages if "Master" in m.senders}
    from_drive = [m for m in logged if (m.arbitration_id & 0x1F) not in master_cmds]
    to_drive = [m for m in logged if (m.arbitration_id & 0x1F) in master_cmds]
    assert len(to_drive) == sent
    summary = json.loads((out / "summary.json").read_text())
    assert len(from_drive) == summary["bus"]["drive_tx_frames"]
    assert summary["bus"]["watchdog_trips"] == 1
    assert summary["bus"]["final_state"] == "Fault"
    assert summary["bus"]["drive_rx_rejected"] == 0


def _stream(bus, seconds, amp, omega, t_offset=0.0, sent=None):
    """SetVelocity at 100 Hz on absolute deadlines for `seconds`, draining
    what arrives; returns the number of frames sent."""
    t0 = time.monotonic()
    k = 0
    while k * 0.01 < seconds:
        t = t_offset + k * 0.01
        send(bus, "SetVelocity", Vd=amp * math.sin(omega * t),
             VdDot=amp * omega * math.cos(omega * t))
        k += 1
        while time.monotonic() < t0 + k * 0.01:
            bus.recv(timeout=max(0.0, t0 + k * 0.01 - time.monotonic()))
    return k


def _heartbeat_where(bus, pred, timeout_s=WAIT_S):
    """Read bus until a heartbeat of NODE satisfies pred (its signals), with
    a deadline; that heartbeat's signals, or None."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        m = bus.recv(timeout=max(0.0, deadline - time.monotonic()))
        name, sig = decode(m) if m is not None else (None, None)
        if name == "Heartbeat" and pred(sig):
            return sig
    return None


def test_a_stall_costs_ticks_not_a_burst(live):
    """The SIL process is stopped (SIGSTOP) for 80 ms
    while the master streams.  The firmware must not run the missed ticks
    back to back (a burst that extrapolates v_d and then steps it back:
    a 5.3 m/s error spike after a 36 ms stall); the missed ticks are
    counted, the plant runs through them with the force held, and the
    metrics leave the stall out."""
    proc, port, out = live
    bus = can.Bus(interface="socketcand", host="127.0.0.1", port=port, channel="can0",
                  tcp_tune=True)
    try:
        send(bus, "Command", Command=1)
        _stream(bus, 1.5, 1.0, 5.0)
        proc.send_signal(signal.SIGSTOP)
        try:
            _stream(bus, 0.08, 1.0, 5.0, t_offset=1.5)   # frames queue in the socket
        finally:
            proc.send_signal(signal.SIGCONT)
        _stream(bus, 2.5, 1.0, 5.0, t_offset=1.58)
        send(bus, "Command", Command=2)
        # the drive has handled the Disable: its heartbeat (every 100 ms) no
        # longer says OperationEnabled (a watchdog trip on a stalled master
        # would also have ended it; nothing below depends on which)
        assert _heartbeat_where(bus, lambda s: s["State"] != 1), \
            f"still OperationEnabled {WAIT_S} s after the Disable"
    finally:
        bus.shutdown()
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=10)
    assert proc.returncode == 0, proc.stderr.read()
    s = json.loads((out / "summary.json").read_text())
    live_figs = s["live"]
    print("live:", live_figs, "metrics:", s["metrics"])
    # the stop itself: at least 60 of its 80 periods missed (a loaded host
    # may add stalls of its own; they are handled the same way)
    assert live_figs["stalls"] >= 1 and live_figs["stalls_left_out"] >= 1
    assert live_figs["missed_ticks"] >= 60
    assert live_figs["stall_max_s"] >= 0.06
    # no spike: 1 sin(5t) at 100 Hz tracks within a few mm/s; a burst of
    # extrapolated set-points would have put ~0.4 m/s in the metrics
    # (a loaded host stalls often and leaves much out: some must remain,
    # unless the host stalled again and again, every 0.2 s of the 2.5 s
    # after the stop: then there is nothing left to measure, and the
    # summary shows why)
    if s["metrics"]["window_samples"] == 0 and live_figs["stalls_left_out"] >= 12:
        pytest.skip(f"host too loaded to measure: {live_figs['stalls_left_out']} stalls "
                    f"of >= 5 ms left every sample out")
    assert s["metrics"]["window_samples"] > 0
    assert s["metrics"]["max_err_m_per_s"] < 0.1
    # plant time kept up with wall time: ticks + missed cover the run
    assert s["ticks"] + live_figs["missed_ticks"] == pytest.approx(
        live_figs["wall_s"] * 1000, rel=0.02)


def _raw_client(port):
    """A socketcand client on a plain TCP socket, in raw mode: the test
    decides how many frames go into one TCP write."""
    import socket
    sock = socket.create_connection(("127.0.0.1", port), timeout=5)
    buf = b""

    def expect(token):
        nonlocal buf
        while token not in buf:
            chunk = sock.recv(4096)
            assert chunk, f"connection closed waiting for {token!r}"
            buf += chunk
        buf = buf[buf.index(token) + len(token):]
    expect(b"< hi >")
    sock.sendall(b"< open can0 >")
    expect(b"< ok >")
    sock.sendall(b"< rawmode >")
    expect(b"< ok >")
    return sock


def _send_line(name, **signals):
    msg = DBC.get_message_by_name(name)
    data = msg.encode(signals)
    return f"< send {fid(name):03X} {len(data)} {' '.join(f'{b:02X}' for b in data)} >".encode()


def test_param_write_and_enable_in_one_tcp_write_drive(live):
    """End to end: ParamWrite k=50 and Enable in ONE TCP
    write (so the drive handles both in one tick), then v_d = 1 m/s.  The
    drive used to report OperationEnabled while commanding 0 N forever.
    summary.json reports k at the start (100) and in force at the end (50)."""
    proc, port, out = live
    sock = _raw_client(port)
    try:
        k_id = DBC.get_message_by_name("ParamWrite").get_signal_by_name("ParamId") \
            .conversion.choice_to_number("k")
        sock.sendall(_send_line("ParamWrite", ParamId=k_id, Value=50.0)
                     + _send_line("Command", Command=1))
        t0 = time.monotonic()
        k = 0
        while k * 0.01 < 1.5:
            sock.sendall(_send_line("SetVelocity", Vd=1.0, VdDot=0.0))
            k += 1
            time.sleep(max(0.0, t0 + k * 0.01 - time.monotonic()))
        sock.sendall(_send_line("Command", Command=2))
    finally:
        sock.close()
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=10)
    assert proc.returncode == 0, proc.stderr.read()
    s = json.loads((out / "summary.json").read_text())
    assert s["params"]["k"] == 100 and s["params_end"]["k"] == 50
    assert s["drive"]["param_writes"] == 1
    assert s["metrics"]["max_abs_u_n"] > 50.0          # it drove
    rows = list(csv.DictReader(open(out / "trace.csv")))
    moving = [r for r in rows if float(r["vd"]) == 1.0]
    assert moving and max(float(r["v"]) for r in moving) > 0.9


def _received(sock, token, timeout_s=WAIT_S):
    """Read sock until token has arrived (True) or timeout_s [s] have passed
    or the connection closed (False)."""
    deadline = time.monotonic() + timeout_s
    got = b""
    while token not in got:
        left = deadline - time.monotonic()
        if left <= 0.0:
            return False
        sock.settimeout(left)
        try:
            chunk = sock.recv(65536)
        except socket.timeout:
            return False
        if not chunk:
            return False
        got = got[-len(token):] + chunk     # a token split over two reads
    return True


class _LineReader(threading.Thread):
    """Collects the lines of a stream (the SIL's stderr) as they come."""

    def __init__(self, stream):
        super().__init__(daemon=True)
        self.stream = stream
        self.lines = []

    def run(self):
        for line in self.stream:
            self.lines.append(line)

    def text(self):
        return "".join(self.lines)


def test_summary_counts_each_client(live):
    """Per-client frames, drops and bad lines in summary.json."""
    proc, port, out = live
    stderr = _LineReader(proc.stderr)
    stderr.start()
    good = _raw_client(port)
    bad = _raw_client(port)
    peers = ["%s:%d" % s.getsockname() for s in (good, bad)]
    try:
        good.sendall(_send_line("VersionQuery"))
        bad.sendall(b"< send 20 1 01 >< send 0020 1 01 >< bogus >")   # 2- and 4-digit ids
        # the drive's Version answer: the query was on the bus (frames_in counts
        # a frame when the bus carries it, not when it is queued)
        version = f"< frame {fid('Version'):03X} ".encode()
        assert _received(good, version), "no Version frame for the good client"
        # the answer to the last line: the two refused sends before it (no
        # answer, only counted) have been read as well
        assert _received(bad, b"< error unknown command >"), "no answer to '< bogus >'"
    finally:
        good.close()
        bad.close()
    # the SIL has seen both hang up (the record's disconnect time is set then)
    gone = [f"sil_bus: socketcand client {peer} disconnected" for peer in peers]
    assert wait_until(lambda: all(g in stderr.text() for g in gone), WAIT_S), stderr.text()
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=10)
    stderr.join(10)
    s = json.loads((out / "summary.json").read_text())
    clients = s["bus"]["clients"]
    assert len(clients) == 2
    by_bad = sorted(clients, key=lambda c: c["bad_lines"])
    assert by_bad[0]["bad_lines"] == 0 and by_bad[0]["frames_in"] == 1
    assert by_bad[1]["bad_lines"] == 3 and by_bad[1]["frames_in"] == 0
    assert all(c["disconnect_s"] is not None for c in clients)
    assert s["bus"]["bad_client_lines"] == 3


class Flooder(threading.Thread):
    """A raw TCP socketcand client that sends frames of an id no drive uses
    as fast as TCP allows, and reads (and drops) what it is sent."""

    def __init__(self, port):
        super().__init__(daemon=True)
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=5)
        self.sent = 0
        self.halt = threading.Event()

    def _expect(self, token):
        data = b""
        while token not in data:
            chunk = self.sock.recv(256)
            if not chunk:
                raise ConnectionError("socketcand closed the connection")
            data += chunk

    def run(self):
        self._expect(b"< hi >")
        self.sock.sendall(b"< open can0 >")
        self._expect(b"< ok >")
        self.sock.sendall(b"< rawmode >")
        self._expect(b"< ok >")
        self.sock.setblocking(False)
        line = b"< send 7ff 8 de ad be ef 01 02 03 04 >" * 64
        while not self.halt.is_set():
            try:
                self.sent += self.sock.send(line) // 38
            except BlockingIOError:
                pass
            try:
                while self.sock.recv(65536):
                    pass
            except BlockingIOError:
                pass
            except OSError:
                return

    def stop(self):
        self.halt.set()
        self.join(5)
        self.sock.close()


def test_master_exits_in_bounded_time_on_a_flooded_socketcand(live, tmp_path):
    # with two clients flooding socketcand, 'run
    # --duration 3' was still running at 50 s. Its bound: the wait for the
    # heartbeat (--timeout), Enable's confirmation (--timeout), the stream
    # (--duration), Disable's confirmation (--timeout), the Notifier's stop
    # (1 s) and the drain at shutdown (0.5 s).
    proc, port, out = live
    floods = [Flooder(port), Flooder(port)]
    for f in floods:
        f.start()
    js = tmp_path / "run.json"
    duration, timeout = 2.0, 1.0
    bound = timeout + timeout + duration + timeout + 1.0 + 0.5
    try:
        # both flooders past their handshake and sending
        assert wait_until(lambda: all(f.sent > 0 for f in floods), WAIT_S), \
            [f.sent for f in floods]
        t0 = time.monotonic()
        run = subprocess.run(
            [str(EPAC_MASTER), "-i", "socketcand", "-c", "can0", "--bus-kwargs",
             "host=127.0.0.1", f"port={port}", "run", "--node", str(NODE),
             "--duration", str(duration), "--timeout", str(timeout), "--json", str(js)],
            capture_output=True, text=True, timeout=120)
        took = time.monotonic() - t0
    finally:
        for f in floods:
            f.stop()
    print(f"flooders sent {sum(f.sent for f in floods)} frames; master exit "
          f"{run.returncode} after {took:.1f} s (bound {bound:.1f} s + slack)\n"
          f"{run.stdout}{run.stderr}")
    # the bound, with slack for a loaded machine (the 2026 failure was 50 s+)
    assert took < bound + 30.0
    assert run.returncode in (0, 4, 5), run.stderr     # done, silent or faulted drive
    if run.returncode != 0:
        assert "epac-master: error: node 3" in run.stderr
    if not js.exists():
        # the heartbeat drowned in the flood before the run began (the socketcand
        # server does not limit the bus to 1 Mbit/s yet): a silent node, and
        # what the bounded shutdown left unread, on stderr
        assert run.returncode == 4 and "node 3 is silent" in run.stderr
        assert "busier than this master could read: frames were still arriving" \
            in run.stderr
        return
    doc = json.loads(js.read_text())
    assert doc["shutdown"]["drain_s"] == 0.5
    assert doc["frames_received"].get("other ids", 0) > 0       # the flood reached it
    if doc["shutdown"]["unread"] is not None:
        assert "WARNING: the bus was busier than this master could read" in run.stdout
        assert "still arriving after 0.5 s" in doc["shutdown"]["unread"]


def test_master_opens_socketcand_with_tcp_tune(live, monkeypatch):
    # without tcp_tune python-can's socketcand client loses its last frames
    # on close (can.player's final Disable never arrived)
    import can.interfaces.socketcand.socketcand as scd
    from epac_tools import master
    seen = {}
    real = scd.SocketCanDaemonBus.__init__

    def spy(self, *args, **kwargs):
        seen.update(kwargs)
        real(self, *args, **kwargs)
    monkeypatch.setattr(scd.SocketCanDaemonBus, "__init__", spy)
    proc, port, out = live
    code = master.run(["-i", "socketcand", "-c", "can0", "--bus-kwargs", "host=127.0.0.1",
                       f"port={port}", "version", "--node", str(NODE), "--timeout", "2"])
    assert code == 0
    assert seen.get("tcp_tune") is True
    seen.clear()
    code = master.run(["-i", "socketcand", "-c", "can0", "--bus-kwargs", "host=127.0.0.1",
                       f"port={port}", "tcp_tune=False", "version", "--node", str(NODE),
                       "--timeout", "2"])
    assert code == 0 and seen.get("tcp_tune") is False


def test_keep_step_runs_late_instead_of_stalling(tmp_path):
    """--keep-step: the SIL stopped (SIGSTOP) for 80 ms misses no tick of
    the drive's; the schedule shifts by what was lost (summary.json
    live.shifts, shifted_s), and plant time is the ticks' (wall time less
    the shifts)."""
    out = tmp_path / "live"
    proc = subprocess.Popen(
        [str(SIL), "--live", "--keep-step", "--paper", "--bus", "socketcand:0",
         "--node", str(NODE), "--timeout", "60", "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        assert "live on socketcand:0" in line, line + proc.stderr.read()
        time.sleep(0.3)                    # the stall below is what is tested
        proc.send_signal(signal.SIGSTOP)
        time.sleep(0.08)
        proc.send_signal(signal.SIGCONT)
        time.sleep(0.3)
    finally:
        proc.send_signal(signal.SIGCONT)
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=WAIT_S)
    assert proc.returncode == 0, proc.stderr.read()
    s = json.loads((out / "summary.json").read_text())
    live_figs = s["live"]
    assert live_figs["stalls"] == 0 and live_figs["missed_ticks"] == 0, live_figs
    assert live_figs["shifts"] >= 1 and live_figs["shifted_s"] >= 0.06, live_figs
    # every period the plant lived through was a tick of the drive's
    assert s["ticks"] == pytest.approx((live_figs["wall_s"] - live_figs["shifted_s"]) * 1000,
                                       abs=5 + 0.02 * s["ticks"])
