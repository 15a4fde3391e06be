"""The socketcand backend of the SIL bus (sil/sil_bus_socketcand.c) against
python-can's own "socketcand" client.

A small C program, tests/tools/bus_relay.c, opens `socketcand:0`, prints the
port, and attaches one local endpoint that echoes every frame back with
id + 1.  The tests connect python-can clients to it and check what a bus
must do: clients see each other's frames and the local endpoint's, never
their own; the candump -L log holds every frame exactly once and reads back
with can.LogReader and `cantools decode`; a client leaving disturbs nobody.
And the protocol as socketcand has it: python-can's
can.detect_available_configs(["socketcand"]) finds the bus by its UDP
beacon; only the configured channel opens; unknown commands get socketcand's
error; and a client flooding frames is held to what 1 Mbit/s
carries, its excess dropped and counted for it alone, while another client's
frames all get through.
"""

import collections
import pathlib
import re
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time

import can
import cantools
import pytest

from waiting import wait_until

ROOT = pathlib.Path(__file__).resolve().parents[2]
DBC = ROOT / "firmware" / "protocol" / "epac.dbc"
RELAY_SRC = ROOT / "tests" / "tools" / "bus_relay.c"
RELAY_SECONDS = 60  # upper bound; each test stops its relay itself
RECV_TIMEOUT_S = 2.0
QUIET_S = 0.3  # how long "nothing more arrives" is watched (an absence has no event to wait for)
WAIT_S = 30.0  # deadline of a wait for something that must happen (a loaded 2-core machine)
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

    def __init__(self, exe, log_path, spec="socketcand:0"):
        self.log_path = log_path
        self.proc = subprocess.Popen(
            [str(exe), "--bus", spec, "--log", str(log_path),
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

    def clients(self):
        """The per-client records the relay printed at exit (after stop()),
        in connection order: [{"peer": ..., "frames_in": int, ...}]."""
        out = []
        for line in self.stderr.splitlines():
            m = re.match(r"bus_relay: client (\S+) (.*)$", line)
            if m:
                rec = {"peer": m.group(1)}
                for kv in m.group(2).split():
                    k, v = kv.split("=")
                    rec[k] = float(v) if "." in v else int(v)
                out.append(rec)
        return out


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


# --------------------------------------------------------------------------
# socketcand as socketcand does it and the bus capacity

DETECT_TRIES = 8            # each detect call listens up to 3.1 s
BEACON_OFF_WATCH_S = 2.5    # more than two beacon periods (1 s)
BITRATE_BPS = 1_000_000
IDLE_CREDIT_S = 0.010       # SIL_BUS_IDLE_CREDIT_US
BITS_STD8 = 135             # an 8-byte 11-bit frame, worst-case stuffing
FLOOD_S = 2.0
GOOD_PERIOD_S = 0.01
FLOOD_ID = 0x7FF
GOOD_ID = 0x123


@pytest.fixture
def relay_factory(relay_exe, tmp_path):
    started = []

    def start(spec):
        r = Relay(relay_exe, tmp_path / f"bus{len(started)}.log", spec)
        started.append(r)
        return r
    yield start
    for r in started:
        if r.proc.poll() is None:
            r.stop()
        sys.stderr.write(r.stderr)


class RawClient:
    """A socketcand client on a plain TCP socket that reads each reply as it
    comes: reply() waits for the next "< ... >" with a deadline, closed()
    for the server to end the connection, assert_quiet() watches that
    nothing more comes."""

    def __init__(self, port):
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=RECV_TIMEOUT_S)
        self.buf = b""
        self.eof = False

    def send(self, command):
        self.sock.sendall(command.encode("ascii"))

    def _read(self, timeout_s):
        """One recv of at most timeout_s [s]; False when nothing came."""
        self.sock.settimeout(max(timeout_s, 1e-3))
        try:
            chunk = self.sock.recv(4096)
        except socket.timeout:
            return False
        self.eof = self.eof or not chunk
        self.buf += chunk
        return bool(chunk)

    def reply(self):
        deadline = time.monotonic() + WAIT_S
        while b">" not in self.buf:
            left = deadline - time.monotonic()
            assert not self.eof, f"server closed the connection: {self.buf!r}"
            assert left > 0.0, f"no reply within {WAIT_S} s: {self.buf!r}"
            self._read(left)
        end = self.buf.index(b">") + 1
        msg, self.buf = self.buf[:end], self.buf[end:]
        return msg.decode("ascii")

    def closed(self):
        deadline = time.monotonic() + WAIT_S
        while not self.eof and time.monotonic() < deadline:
            self._read(deadline - time.monotonic())
        assert self.eof, f"server did not close the connection within {WAIT_S} s: {self.buf!r}"
        assert self.buf == b"", f"more after the last reply: {self.buf!r}"

    def assert_quiet(self):
        assert not self._read(QUIET_S) and self.buf == b"", f"unexpected {self.buf!r}"

    def close(self):
        self.sock.close()


def test_detect_available_configs_finds_the_bus(relay_factory):
    """python-can's discovery finds the relay by its beacon (to 127.0.0.1),
    and the config it returns opens the bus.  Other SILs on this machine may
    beacon too: a config with our port is looked for, a busy UDP port 42000
    (another detect running) is retried."""
    relay = relay_factory("socketcand:0")
    found = None
    for _ in range(DETECT_TRIES):
        configs = can.detect_available_configs(["socketcand"])
        found = next((c for c in configs if c.get("port") == relay.port), None)
        if found is not None:
            break
    assert found == {"interface": "socketcand", "host": "127.0.0.1", "port": relay.port,
                     "channel": CHANNEL}
    bus = can.Bus(**found)
    try:
        bus.send(can.Message(arbitration_id=0x021, data=[9], is_extended_id=False))
        assert key(recv_n(bus, 1)[0]) == (0x022, False, b"\x09")  # the relay's echo
    finally:
        bus.shutdown()


def test_beacon_off_is_not_found(relay_factory):
    relay = relay_factory("socketcand:0,beacon=off")
    end = time.monotonic() + BEACON_OFF_WATCH_S
    listened = False
    while time.monotonic() < end:
        try:
            configs = can.interfaces.socketcand.socketcand.detect_beacon(timeout_ms=500)
        except OSError:  # UDP port 42000 taken by another listener just now
            time.sleep(0.1)
            continue
        listened = True
        assert all(c.get("port") != relay.port for c in configs), configs
    assert listened, "could not listen on UDP port 42000 at all"


def test_only_the_configured_channel_opens(relay_factory):
    relay = relay_factory("socketcand:0,channel=vcan7")
    with pytest.raises(can.CanError, match="could not open bus"):
        can.Bus(interface="socketcand", host="127.0.0.1", port=relay.port, channel=CHANNEL)
    bus = can.Bus(interface="socketcand", host="127.0.0.1", port=relay.port, channel="vcan7")
    try:
        bus.send(can.Message(arbitration_id=0x030, data=[1], is_extended_id=False))
        assert key(recv_n(bus, 1)[0]) == (0x031, False, b"\x01")
    finally:
        bus.shutdown()
    assert relay.stop() == 0
    first, second = relay.clients()
    assert first["bad_lines"] == 1 and first["frames_in"] == 0
    assert second["bad_lines"] == 0 and second["frames_in"] == 1


def test_unknown_and_unsupported_commands_answered_as_socketcand(relay_factory):
    relay = relay_factory("socketcand:0")
    raw = RawClient(relay.port)
    try:
        assert raw.reply() == "< hi >"
        # each answer read before the next command; "< send 20 1 01 >" (a 2-digit
        # id) is refused without an answer, as socketcand does: the next reply is
        # rawmode's
        for command, answer in [("< open can0 >", "< ok >"),
                                ("< filter 0 0 123 1 FF >", "< error filter not supported >"),
                                ("< frobnicate >", "< error unknown command >"),
                                ("< send 20 1 01 >", None),
                                ("< rawmode >", "< ok >"),
                                ("< filter 0 0 123 1 FF >", "< error unknown command >"),
                                ("< echo >", "< echo >")]:
            raw.send(command)
            if answer is not None:
                assert raw.reply() == answer, command
        raw.assert_quiet()
    finally:
        raw.close()
    refused = RawClient(relay.port)
    try:
        assert refused.reply() == "< hi >"
        refused.send("< open vcan0 >")
        assert refused.reply() == "< error could not open bus >"
        refused.closed()
    finally:
        refused.close()
    assert relay.stop() == 0
    assert "bad_client_lines=5" in relay.stderr


def test_error_frame_text_is_what_python_can_reads():
    """The text test_bus.c asserts for an error frame of class 0x004 reads in
    python-can as that error frame."""
    msg = can.interfaces.socketcand.socketcand.convert_ascii_message_to_can_message(
        "< error 004 12.500000 >")
    assert msg.is_error_frame and msg.arbitration_id == 0x004 and msg.timestamp == 12.5


def logged_count(path, frame_id):
    """Frames of 11-bit id frame_id in the complete lines of a candump -L log
    that may still be being written."""
    try:
        text = path.read_text()
    except FileNotFoundError:
        return 0
    return text[:text.rfind("\n") + 1].count(f" {frame_id:03X}#")


def test_flooding_client_is_held_to_the_bit_rate(relay_factory):
    """One client floods 8-byte frames as fast as TCP takes them (in BCM
    mode, so it reads nothing) while a python-can client sends one frame
    every 10 ms.  The log holds at most what 1 Mbit/s carries over the
    relay's whole life (measured around it, so a slow machine only makes the
    bound looser), the flooder's excess is counted as its drops, and every
    frame of the other client is on the bus."""
    t_start = time.monotonic()
    relay = relay_factory("socketcand:0,beacon=off")
    flooder = socket.create_connection(("127.0.0.1", relay.port), timeout=RECV_TIMEOUT_S)
    assert flooder.recv(64) == b"< hi >"
    flooder.sendall(b"< open can0 >")
    assert flooder.recv(64) == b"< ok >"
    stop = threading.Event()
    line = f"< send {FLOOD_ID:03X} 8 11 22 33 44 55 66 77 88 >".encode("ascii")
    block = line * 1000

    def flood():
        while not stop.is_set():
            try:
                flooder.sendall(block)
            except OSError:
                return
    worker = threading.Thread(target=flood, daemon=True)
    worker.start()
    good = client(relay)
    sent = 0
    try:
        end = time.monotonic() + FLOOD_S
        while time.monotonic() < end:
            good.send(can.Message(arbitration_id=GOOD_ID, data=[sent & 0xFF], is_extended_id=False))
            sent += 1
            time.sleep(GOOD_PERIOD_S)   # the pace of the good client, not a wait
        # every good frame has been through TCP and on the bus: the log (written
        # out at least once a second) holds all of them
        wait_until(lambda: logged_count(relay.log_path, GOOD_ID) >= sent, WAIT_S, poll_s=0.1)
    finally:
        stop.set()
        good.shutdown()
    assert relay.stop() == 0
    life_s = time.monotonic() - t_start
    flooder.close()
    worker.join(timeout=10)

    flood_lines = good_lines = 0
    with open(relay.log_path) as f:
        for text in f:
            frame_id = text.split()[2].split("#")[0]
            flood_lines += frame_id == f"{FLOOD_ID:03X}"
            good_lines += frame_id == f"{GOOD_ID:03X}"
    bound = (life_s + IDLE_CREDIT_S) * BITRATE_BPS / BITS_STD8
    print(f"flood frames on the bus {flood_lines} (bound {bound:.0f} over {life_s:.2f} s), "
          f"good {good_lines} of {sent}")
    assert flood_lines <= bound
    assert good_lines == sent
    flood_rec, good_rec = relay.clients()
    assert flood_rec["frames_in"] == flood_lines
    assert flood_rec["drops_capacity"] > 0
    assert flood_rec["bad_lines"] == 0
    assert good_rec["frames_in"] == sent and good_rec["drops_capacity"] == 0
    assert good_rec["bad_lines"] == 0
