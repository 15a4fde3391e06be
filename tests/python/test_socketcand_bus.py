"""The socketcand backend of the SIL bus (sil/sil_bus_socketcand.c) against
python-can's own "socketcand" client.

A small C program, tests/tools/bus_relay.c, opens `socketcand:0`, prints the
port, and attaches one local endpoint that echoes every frame back with
id + 1.  The tests connect python-can clients to it and check what a bus
must do: clients see each other's frames and the local endpoint's, never
their own; the candump -L log holds every frame exactly once and reads back
with can.LogReader and `cantools decode`; a client leaving disturbs nobody.
"""

import collections
import pathlib
import shutil
import signal
import subprocess
import sys

import can
import cantools
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
DBC = ROOT / "firmware" / "protocol" / "epac.dbc"
RELAY_SRC = ROOT / "tests" / "tools" / "bus_relay.c"
RELAY_SECONDS = 60  # upper bound; each test stops its relay itself
RECV_TIMEOUT_S = 2.0
QUIET_S = 0.3  # how long "nothing more arrives" is watched
CHANNEL = "can0"
LOG_IFACE = "socketcand0"
ECHO_ID_OFFSET = 1
SET_VELOCITY = "SetVelocity"
SETPOINTS_M_PER_S = [0.5, -1.25, 2.0, 0.0, 79.5]


@pytest.fixture(scope="module")
def relay_exe(tmp_path_factory):
    """Build the libraries with make, then bus_relay with cc against them."""
    cc = shutil.which("cc")
    if cc is None or shutil.which("make") is None:
        pytest.skip("needs cc and make")
    subprocess.run(
        ["make", "--no-print-directory", "build/host/libsil.a", "build/host/libepac.a"],
        cwd=ROOT, check=True, stdout=subprocess.DEVNULL,
    )
    exe = tmp_path_factory.mktemp("relay") / "bus_relay"
    subprocess.run(
        [cc, "-std=c11", "-Wall", "-Wextra", "-Werror", "-O2",
         "-Ifirmware/include", "-Ihal", "-Isil", str(RELAY_SRC),
         "-Wl,--start-group", "build/host/libsil.a", "build/host/libepac.a", "-Wl,--end-group",
         "-lm", "-o", str(exe)],
        cwd=ROOT, check=True,
    )
    return exe


class Relay:
    """A running bus_relay: its port, its log, and stop() to end it."""

    def __init__(self, exe, log_path):
        self.log_path = log_path
        self.proc = subprocess.Popen(
            [str(exe), "--bus", "socketcand:0", "--log", str(log_path),
             "--seconds", str(RELAY_SECONDS)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )
        line = self.proc.stdout.readline()
        if not line.strip().isdigit():
            self.proc.kill()
            raise RuntimeError(f"bus_relay printed no port: {line!r} {self.proc.stderr.read()}")
        self.port = int(line)
        self.stderr = ""

    def stop(self):
        """SIGTERM, wait; the relay closes (and so flushes) its log."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        _, self.stderr = self.proc.communicate(timeout=10)
        return self.proc.returncode


@pytest.fixture
def relay(relay_exe, tmp_path):
    r = Relay(relay_exe, tmp_path / "bus.log")
    yield r
    if r.proc.poll() is None:
        r.stop()
    sys.stderr.write(r.stderr)


def client(relay):
    return can.Bus(interface="socketcand", host="127.0.0.1", port=relay.port, channel=CHANNEL)


def recv_n(bus, n):
    """Exactly the next n messages (fails on a timeout)."""
    got = []
    for _ in range(n):
        msg = bus.recv(timeout=RECV_TIMEOUT_S)
        assert msg is not None, f"timed out after {len(got)} of {n} messages: {got}"
        got.append(msg)
    return got


def assert_quiet(bus):
    msg = bus.recv(timeout=QUIET_S)
    assert msg is None, f"unexpected message {msg}"


def key(msg):
    return (msg.arbitration_id, msg.is_extended_id, bytes(msg.data))


def test_two_clients_see_each_other_and_the_echo(relay):
    a = client(relay)
    b = client(relay)
    try:
        a.send(can.Message(arbitration_id=0x021, data=[1, 2, 3], is_extended_id=False))
        got_b = recv_n(b, 2)
        assert [key(m) for m in got_b] == [(0x021, False, b"\x01\x02\x03"),
                                           (0x022, False, b"\x01\x02\x03")]
        got_a = recv_n(a, 1)  # the echo, but not its own frame
        assert key(got_a[0]) == (0x022, False, b"\x01\x02\x03")
        assert_quiet(a)

        b.send(can.Message(arbitration_id=0x1ABCDEF0, data=b"", is_extended_id=True))
        assert [key(m) for m in recv_n(a, 2)] == [(0x1ABCDEF0, True, b""),
                                                  (0x1ABCDEF1, True, b"")]
        assert [key(m) for m in recv_n(b, 1)] == [(0x1ABCDEF1, True, b"")]
        assert_quiet(b)
    finally:
        a.shutdown()
        b.shutdown()


def test_log_has_every_frame_once_and_reads_back(relay):
    db = cantools.database.load_file(str(DBC))
    sv = db.get_message_by_name(SET_VELOCITY)
    a = client(relay)
    b = client(relay)
    sent = []
    try:
        for vd in SETPOINTS_M_PER_S:
            data = sv.encode({"Vd": vd, "VdDot": 2.0 * vd})
            msg = can.Message(arbitration_id=sv.frame_id, data=data, is_extended_id=False)
            a.send(msg)
            sent.append(key(msg))
        extra = can.Message(arbitration_id=0x12345, data=[0xAB], is_extended_id=True)
        a.send(extra)
        sent.append(key(extra))
        got = recv_n(b, 2 * len(sent))  # each frame and its echo
        assert_quiet(b)
    finally:
        a.shutdown()
        b.shutdown()
    assert relay.stop() == 0
    echoes = [(i + ECHO_ID_OFFSET, ext, d) for (i, ext, d) in sent]
    assert collections.Counter(key(m) for m in got) == collections.Counter(sent + echoes)

    # the log: every frame exactly once, in bus order (frame before its echo)
    lines = relay.log_path.read_text().splitlines()
    assert len(lines) == 2 * len(sent)
    logged = list(can.LogReader(str(relay.log_path)))
    assert len(logged) == len(lines)
    assert all(m.channel == LOG_IFACE for m in logged)
    assert collections.Counter(key(m) for m in logged) == collections.Counter(sent + echoes)
    for frame, echo in zip(sent, echoes):
        assert [key(m) for m in logged].index(frame) < [key(m) for m in logged].index(echo)
    stamps = [m.timestamp for m in logged]
    assert stamps == sorted(stamps)

    # and cantools reads it: each SetVelocity decodes to what was encoded
    out = subprocess.run(
        [sys.executable, "-m", "cantools", "decode", "-s", str(DBC)],
        input=relay.log_path.read_text(), capture_output=True, text=True, check=True,
    ).stdout.splitlines()
    assert len(out) == len(lines)
    decoded = [line for line in out if f":: {SET_VELOCITY}(" in line]
    assert len(decoded) == len(SETPOINTS_M_PER_S)
    for line, vd in zip(decoded, SETPOINTS_M_PER_S):
        assert f"Vd: {vd} m/s" in line, line
        assert f"VdDot: {2.0 * vd} m/s^2" in line, line


def test_a_client_leaving_does_not_disturb_the_others(relay):
    a = client(relay)
    b = client(relay)
    c = client(relay)
    try:
        a.send(can.Message(arbitration_id=0x010, data=[0], is_extended_id=False))
        for bus in (b, c):
            assert [key(m) for m in recv_n(bus, 2)] == [(0x010, False, b"\x00"), (0x011, False, b"\x00")]
        c.shutdown()  # hangs up without a word, with frames on the way to it
        for i in range(1, 50):
            a.send(can.Message(arbitration_id=0x010, data=[i], is_extended_id=False))
        got = recv_n(b, 2 * 49)
        assert [m.data[0] for m in got if m.arbitration_id == 0x010] == list(range(1, 50))
        assert [m.data[0] for m in got if m.arbitration_id == 0x011] == list(range(1, 50))
        d = client(relay)  # and someone new can still join
        try:
            b.send(can.Message(arbitration_id=0x030, data=[7], is_extended_id=False))
            assert [key(m) for m in recv_n(d, 2)] == [(0x030, False, b"\x07"), (0x031, False, b"\x07")]
        finally:
            d.shutdown()
        # a: the echoes of its own 1 + 49 frames, then b's frame and its echo
        got_a = recv_n(a, 1 + 49 + 2)
        assert [m.arbitration_id for m in got_a] == [0x011] * 50 + [0x030, 0x031]
        assert_quiet(a)
    finally:
        a.shutdown()
        b.shutdown()
    assert relay.stop() == 0
    assert "connected" in relay.stderr and "disconnected" in relay.stderr
    assert "bad_client_lines=0" in relay.stderr
    assert "client_drops=0" in relay.stderr
