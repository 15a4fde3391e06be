"""Tests of epac-master (epac_tools.master) and epac_tools.protocol.

The drive is a fake implemented here: a thread on python-can's ``virtual``
interface that follows the drive's documented behaviour (state machine,
SetVelocity watchdog, heartbeat, telemetry A/B/C with one Seq per sample,
parameters, version). Options make it misbehave on purpose (skipped Seq
values, a known tracking error, faulted, refusing writes), so every figure
of the master's summary can be checked exactly. The master runs in-process
through ``master.run(argv)``.
"""

from __future__ import annotations

import json
import math
import threading
import time
import uuid

import can
import can.interfaces.virtual as virtual
import pytest

from epac_tools import master
from epac_tools.protocol import BROADCAST_NODE, Protocol, split_id
from epac_tools.scenario import ScenarioError, parse_scenario
from epac_tools.seq import SeqTracker
from waiting import wait_until

PROTO = Protocol()
PID = PROTO.param_ids
TOL_FLOAT32 = 1e-5       # telemetry Vd is 24 bit, 1e-5 m/s per step


class FakeDrive(threading.Thread):
    """A drive on a virtual bus channel, as the protocol describes it.

    Records every frame it received (``received``) and sent (``sent``).
    Its SetVelocity watchdog is 1 s by default, not the drive's 100 ms, so
    that a master stalled by a loaded machine does not fail tests that are
    not about the watchdog (the silent-stop test sets 0.1 s).
    With ``wait_for_peer`` it sends nothing until a second bus joins the
    channel; with ``quiet_after_disable`` it goes silent after the first
    heartbeat that follows a Disable, so its ``sent`` list is exactly what
    the master could have seen.
    """

    def __init__(self, channel, node=1, *, state=0, fault=0,
                 heartbeat_s=0.1, telemetry_hz=100.0, watchdog_s=1.0,
                 v_error=0.0, skip_seq=(), telemetry_always=False,
                 refuse=None, wait_for_peer=True, quiet_after_disable=False,
                 protocol=1):
        super().__init__(daemon=True)
        self.channel = channel
        self.node = node
        self.state = state
        self.fault = fault
        self.heartbeat_s = heartbeat_s
        self.telemetry_hz = telemetry_hz
        self.watchdog_s = watchdog_s
        self.v_error = v_error
        self.skip_seq = set(skip_seq)
        self.telemetry_always = telemetry_always
        self.refuse = dict(refuse or {})
        self.wait_for_peer = wait_for_peer
        self.quiet_after_disable = quiet_after_disable
        self.protocol = protocol            # Version's ProtocolVersion
        self.params = {pid: 1.0 for pid in PROTO.param_names}
        self.params[PID["watchdog_ms"]] = 100.0
        self.params[PID["telemetry_hz"]] = telemetry_hz
        self.params[PID["v_max"]] = 0.0          # no velocity limit (the fake has none)
        self.received: list[can.Message] = []
        self.sent: list[can.Message] = []
        self.stage: dict | None = None       # an open atomic set: pid -> value
        self.commits: list[tuple[int, int]] = []   # (Op, Status) of each ParamCommit
        self.vd = 0.0
        self.seq = 0
        self.samples = 0
        self.counter = 0
        self.quiet = False
        self._disable_seen = False
        self._halt = threading.Event()
        self.bus = can.Bus(interface="virtual", channel=channel)

    # -- helpers -----------------------------------------------------------
    def _send(self, name, signals):
        if self.quiet:
            return
        msg = PROTO.encode(name, self.node, signals)
        self.bus.send(msg)
        self.sent.append(msg)

    def _heartbeat(self):
        self._send("Heartbeat", {
            "State": self.state, "FaultCode": self.fault,
            "FlagRxRejected": 0, "FlagTxOverflow": 0, "FlagSaturated": 0,
            "FlagAdaptFrozen": 0,
            "FlagWatchdogOn": int(self.watchdog_s is not None),
            "FlagParamRefused": 0, "FlagPortAlarm": 0, "FlagParamStoreBad": 0,
            "Counter": self.counter,
            "RxErrorCount": 0, "TxOverflowCount": 0})
        self.counter = (self.counter + 1) % 256
        if self._disable_seen and self.quiet_after_disable:
            self.quiet = True

    def _telemetry(self):
        seq = self.seq
        self.seq = (self.seq + 1) % 256
        self.samples += 1
        if seq in self.skip_seq:
            self.skip_seq.discard(seq)      # skipped on purpose, once
            return
        enabled = self.state == 1
        vd = self.vd if enabled else 0.0
        v = vd + self.v_error if enabled else 0.0
        self._send("TelemetryA", {"Seq": seq, "V": v, "Vd": vd})
        self._send("TelemetryB", {"Seq": seq, "U": 0.0,
                                  "AlphaHat": 0.5 + 0.001 * (self.samples % 100)})
        self._send("TelemetryC", {"Seq": seq, "ZHat": 0.0, "Eo": 0.0})

    def _handle(self, msg, now):
        node, cmd = split_id(msg.arbitration_id)
        if node not in (self.node, BROADCAST_NODE):
            return
        dec = PROTO.decode(msg)
        if dec is None:
            return
        s = dec.signals
        if dec.name in ("Command", "CommandBroadcast"):
            c = s["Command"]
            if c == 1 and self.state == 0:
                self.state = 1
                self.last_sv = now
            elif c == 2:
                if self.state == 1:
                    self.state = 0
                self._disable_seen = True
            elif c == 3 and self.state in (2, 3):
                self.state, self.fault = 0, 0
            elif c == 4:
                self.state = 2
        elif dec.name == "SetVelocity":
            self.vd = s["Vd"]
            self.last_sv = now
        elif dec.name in ("ParamRead", "ParamWrite"):
            pid = s["ParamId"]
            op = int(dec.name == "ParamWrite")
            status = 0
            if pid not in self.params:
                status = 1
            elif op and self.state != 0:
                status = 3
            elif op and pid in self.refuse:
                status = self.refuse[pid]
            elif op:
                self.params[pid] = s["Value"]
            self._send("ParamResponse", {
                "ParamId": pid, "Status": status, "Op": op,
                "Value": self.params.get(pid, 0.0)})
            if op and status:
                self._send("ParamRefusal", {"ParamId": pid, "Op": op, "Status": status,
                                            "Constraint": 0, "Bound": 0.0})
        elif dec.name == "ParamStage":
            # an atomic set (protocol 6): staged, applied by the Commit
            pid = s["ParamId"]
            status = 0
            if self.stage is None:
                status = 8
            elif pid not in self.params:
                status = 1
            elif pid in self.refuse:
                status = self.refuse[pid]
            else:
                self.stage[pid] = s["Value"]
            self._send("ParamResponse", {"ParamId": pid, "Status": status, "Op": 2,
                                         "Value": s["Value"] if status == 0 else
                                         self.params.get(pid, 0.0)})
            if status:
                self._send("ParamRefusal", {"ParamId": pid, "Op": 2, "Status": status,
                                            "Constraint": 3, "Bound": 1.0})
        elif dec.name == "ParamCommit":
            op, count, status = s["Op"], 0, 0
            if self.state != 0:
                status = 3
            elif op == 0:
                status = 9 if self.stage is not None else 0
                self.stage = {} if self.stage is None else self.stage
            elif op in (1, 2):
                if self.stage is None:
                    status = 8
                else:
                    count = len(self.stage)
                    if op == 1 and s["Count"] != count:
                        status = 10
                    elif op == 1:
                        self.params.update(self.stage)
                    self.stage = None
            self.commits.append((op, status))
            self._send("ParamCommitResponse", {"Op": op, "Status": status, "Count": count,
                                               "BadParamId": 0, "Constraint": 0,
                                               "Bound": 0.0})
        elif dec.name == "VersionQuery":
            self._send("Version", {"FwMajor": 1, "FwMinor": 2, "FwPatch": 3,
                                   "ProtocolVersion": self.protocol, "NodeId": self.node,
                                   "Numeric": 0, "DeviceType": 0x4550})

    # -- thread ------------------------------------------------------------
    def run(self):
        self.last_sv = time.monotonic()
        while self.wait_for_peer and not self._halt.is_set():
            with virtual.channels_lock:
                if len(virtual.channels.get(self.channel, [])) >= 2:
                    break
            time.sleep(0.001)
        t0 = time.monotonic()
        next_hb = t0
        next_tel = t0
        period = 1.0 / self.telemetry_hz
        while not self._halt.is_set():
            now = time.monotonic()
            if now >= next_hb:
                self._heartbeat()
                next_hb += self.heartbeat_s
            if (self.state == 1 or self.telemetry_always) and now >= next_tel:
                self._telemetry()
                next_tel += period
            elif self.state != 1 and not self.telemetry_always:
                next_tel = now
            if self.state == 1 and self.watchdog_s is not None and \
                    now - self.last_sv > self.watchdog_s:
                self.state, self.fault = 3, 1
            wait = max(0.0, min(next_hb, next_tel if self.state == 1 else
                                next_hb) - time.monotonic())
            msg = self.bus.recv(min(wait, 0.005))
            if msg is not None:
                self.received.append(msg)
                self._handle(msg, time.monotonic())

    def stop(self):
        self._halt.set()
        self.join(2.0)
        self.bus.shutdown()


@pytest.fixture
def channel():
    return "epac_" + uuid.uuid4().hex[:8]


@pytest.fixture
def drive_factory(channel):
    drives = []

    def make(**kw):
        d = FakeDrive(kw.pop("channel", channel), **kw)
        drives.append(d)
        d.start()
        return d
    yield make
    for d in drives:
        d.stop()


def bus_args(channel):
    return ["-i", "virtual", "-c", channel]


def run_master(channel, *argv):
    return master.run(bus_args(channel) + list(argv))


# ---------------------------------------------------------------------------
# protocol.py

def test_frame_ids_follow_node_shift():
    assert PROTO.frame_id("SetVelocity", 1) == 0x21
    assert PROTO.frame_id("Heartbeat", 5) == 5 << 5 | 2
    assert PROTO.encode("Command", BROADCAST_NODE,
                        {"Command": 4}).arbitration_id == 0x7E0
    msg = PROTO.encode("TelemetryA", 7, {"Seq": 9, "V": 1.5, "Vd": 1.25})
    dec = PROTO.decode(msg)
    assert (dec.name, dec.node, dec.signals["Seq"]) == ("TelemetryA", 7, 9)
    assert dec.signals["V"] == 1.5
    assert abs(dec.signals["Vd"] - 1.25) < TOL_FLOAT32
    assert PROTO.param_id("telemetry_hz") == 33
    assert PROTO.param_id("0x21") == 33
    assert PROTO.state_name(3) == "Fault" and PROTO.fault_name(1) == "Watchdog"
    assert PROTO.decode(can.Message(arbitration_id=0x001, data=b"",
                                    is_extended_id=False)) is None


def test_scenarios_match_the_sil():
    sine = parse_scenario("sine")
    vd, vd_dot = sine(0.1)
    assert math.isclose(vd, 10 * math.sin(1.0))
    assert math.isclose(vd_dot, 100 * math.cos(1.0))
    assert parse_scenario("sine:2:3")(0.5) == (2 * math.sin(1.5),
                                               6 * math.cos(1.5))
    sq = parse_scenario("square")
    assert sq(0.0) == (10.0, 0.0) and sq(0.999) == (10.0, 0.0)
    assert sq(1.0) == (-10.0, 0.0) and sq(2.0) == (10.0, 0.0)
    assert parse_scenario("square:3:0.5")(0.3) == (-3.0, 0.0)
    for bad in ("sine:1:0", "square:1:-2", "sine:x", "cosine", "sine:1:2:3"):
        with pytest.raises(ScenarioError):
            parse_scenario(bad)


def test_file_scenario(tmp_path):
    f = tmp_path / "traj.csv"
    f.write_text("t,vd\n0,0\n1,2\n2,2\n")
    sc = parse_scenario(f"file:{f}")
    assert sc(-1.0) == (0.0, 0.0)
    assert sc(0.5) == (1.0, 2.0)            # interpolated, segment slope
    assert sc(1.5) == (2.0, 0.0)
    assert sc(5.0) == (2.0, 0.0)            # held after the end
    g = tmp_path / "dot.csv"
    g.write_text("t,vd,vd_dot\n0,0,0\n1,1,4\n")
    assert parse_scenario(f"file:{g}")(0.25) == (0.25, 1.0)
    h = tmp_path / "bad.csv"
    h.write_text("t,vd\n0,0\n0,1\n")
    with pytest.raises(ScenarioError, match=r"bad.csv:3"):
        parse_scenario(f"file:{h}")


def test_seq_tracker_counts_gaps_across_the_wrap():
    t = SeqTracker()
    for v in [250, 251, 253, 254, 255, 0, 3, 3, 4]:
        t.update(v)
    assert (t.gap_count, t.missing, t.duplicates) == (2, 3, 1)
    assert [(g.before, g.after, g.missing, g.index) for g in t.gaps] == \
        [(251, 253, 1, 2), (0, 3, 2, 6)]
    # Loss is what the counter says: a step of 2 skipped one value
    # however long it took; a step long enough for a whole wrap more is
    # flagged as unresolved, with what the time suggests (258 steps).
    t = SeqTracker(period_s=0.01)
    t.update(10, 0.0)
    t.update(12, 2.58)                      # 258 steps later, or 2
    assert (t.missing, t.gap_count, t.unresolved_count) == (1, 1, 1)
    u = t.unresolved[0]
    assert (u.before, u.after, u.missing, u.missing_by_time) == (10, 12, 1, 257)
    assert u.interval_s == pytest.approx(2.58)


# ---------------------------------------------------------------------------
# run

def test_run_streams_and_reports_zero_error(channel, drive_factory,
                                            tmp_path, capsys):
    drive = drive_factory()
    js = tmp_path / "s.json"
    code = run_master(channel, "run", "--node", "1", "--scenario", "sine",
                      "--rate", "100", "--duration", "0.5", "--json", str(js))
    out = capsys.readouterr().out
    assert code == 0, out
    doc = json.loads(js.read_text())
    # 50 slots; a slot missed by more than a period (a loaded CI machine)
    # is skipped, never sent late.
    assert doc["pacing"]["frames"] + doc["pacing"]["skipped_slots"] == 50
    assert doc["pacing"]["frames"] >= 10     # (how many: the machine's load)
    assert doc["frames_sent"]["SetVelocity"] == doc["pacing"]["frames"] \
        + doc["pacing"]["hold_frames"]
    assert doc["frames_sent"]["Command"] == 2            # Enable, Disable
    assert doc["tracking"]["samples"] >= 10
    assert doc["tracking"]["rms_m_per_s"] < TOL_FLOAT32
    assert doc["tracking"]["max_abs_m_per_s"] < TOL_FLOAT32
    assert doc["seq_gaps"]["TelemetryA"]["gaps"] == 0
    assert doc["heartbeats"]["counter_gaps"] == 0
    assert doc["final_state"]["state"] == "SwitchOnDisabled"
    assert 0.5 <= doc["alpha_hat"]["min"] <= doc["alpha_hat"]["max"] < 0.6
    assert "tracking |V - Vd|" in out and "final state: SwitchOnDisabled" in out
    # The drive got the scenario: every SetVelocity is the sine at a slot
    # k / 100 s, in order (a loaded machine may skip slots, never send one
    # late or twice), the last one late in the run.
    assert drive.state == 0
    slots = []
    for m in drive.received:
        d = PROTO.decode(m)
        if d is not None and d.name == "SetVelocity" and d.signals["Vd"] != 0.0:
            ks = [k for k in range(50)
                  if abs(d.signals["Vd"] - 10 * math.sin(10 * k / 100)) < 1e-4]
            assert ks, d.signals
            slots.append(ks[0])
    # (slot 0 is v_d = 0, like the hold frames, and left out here)
    assert slots == sorted(set(slots))
    assert len(slots) in (doc["pacing"]["frames"] - 1, doc["pacing"]["frames"])
    assert slots[-1] >= 49 - doc["pacing"]["skipped_slots"]
    assert abs(drive.vd - 10 * math.sin(10 * slots[-1] / 100)) < 1e-4


def test_run_reports_a_known_tracking_error(channel, drive_factory, tmp_path,
                                            capsys):
    drive_factory(v_error=0.25)
    js = tmp_path / "s.json"
    code = run_master(channel, "run", "--scenario", "square:2:0.2",
                      "--duration", "0.4", "--json", str(js))
    assert code == 0, capsys.readouterr()
    t = json.loads(js.read_text())["tracking"]
    assert abs(t["rms_m_per_s"] - 0.25) < TOL_FLOAT32
    assert abs(t["max_abs_m_per_s"] - 0.25) < TOL_FLOAT32


def test_run_leaves_nonfinite_telemetry_out(channel, drive_factory, tmp_path,
                                           capsys):
    drive_factory(v_error=math.nan)
    js = tmp_path / "s.json"
    code = run_master(channel, "run", "--duration", "0.3", "--json", str(js))
    out = capsys.readouterr().out
    assert code == 0, out
    doc = json.loads(js.read_text())
    assert doc["tracking"]["samples"] == 0
    assert doc["telemetry_nonfinite"] >= 20
    assert f"WARNING: {doc['telemetry_nonfinite']} NaN/inf telemetry values" in out
    assert doc["alpha_hat"]["min"] is not None


def test_run_finds_seq_gaps_exactly(channel, drive_factory, tmp_path, capsys):
    drive_factory(skip_seq=(10, 30, 31))
    js = tmp_path / "s.json"
    code = run_master(channel, "run", "--duration", "0.5", "--json", str(js))
    out = capsys.readouterr().out
    assert code == 0, out
    doc = json.loads(js.read_text())
    for name in ("TelemetryA", "TelemetryB", "TelemetryC"):
        g = doc["seq_gaps"][name]
        assert (g["gaps"], g["missing"]) == (2, 3)
        assert [(w["before"], w["after"], w["missing"], w["after_frame"])
                for w in g["where"]] == [(9, 11, 1, 10), (29, 32, 2, 29)]
    assert doc["telemetry_samples"] == doc["telemetry_complete_samples"]
    assert "Seq gaps TelemetryA: 2 (3 missing): 9->11 after frame 10, " \
           "29->32 after frame 29" in out


def test_log_holds_every_frame_both_ways(channel, drive_factory, tmp_path,
                                         capsys):
    drive = drive_factory(quiet_after_disable=True)
    log = tmp_path / "run.log"
    code = run_master(channel, "run", "--duration", "0.3", "--telemetry-hz",
                      "100", "--log", str(log))
    assert code == 0, capsys.readouterr()
    # every frame the fake drive saw or sent is in the log (its thread may
    # still be handing over the last one)
    wait_until(lambda: log.exists() and len(log.read_text().splitlines())
               == len(drive.received) + len(drive.sent), timeout_s=10.0)
    lines = log.read_text().splitlines()
    assert all(line.endswith((" T", " R")) for line in lines)
    frames = list(can.LogReader(str(log)))
    assert len(frames) == len(lines)
    tx = [(m.arbitration_id, bytes(m.data)) for m in frames if not m.is_rx]
    rx = [(m.arbitration_id, bytes(m.data)) for m in frames if m.is_rx]
    assert tx == [(m.arbitration_id, bytes(m.data)) for m in drive.received]
    assert rx == [(m.arbitration_id, bytes(m.data)) for m in drive.sent]
    assert any(i == 0x24 for i, _ in tx)                # ParamWrite
    assert drive.params[PID["telemetry_hz"]] == 100.0


def test_stop_mode_silent_reports_the_watchdog(channel, drive_factory,
                                               tmp_path, capsys):
    drive = drive_factory(watchdog_s=0.1)
    js = tmp_path / "s.json"
    code = run_master(channel, "run", "--duration", "0.3", "--stop-mode",
                      "silent", "--json", str(js))
    out = capsys.readouterr().out
    assert code == 0, out
    doc = json.loads(js.read_text())
    assert doc["watchdog"]["tripped"] is True
    assert 0.1 <= doc["watchdog"]["after_s"] < 0.5
    assert doc["final_state"] == {"state": "Fault", "fault": "Watchdog",
                                  "rx_error_count": 0,
                                  "tx_overflow_count": 0}
    assert doc["frames_sent"]["Command"] == 1            # no Disable
    assert "watchdog: tripped" in out
    assert drive.state == 3 and drive.fault == 1


def test_silent_node_exits_4(channel, capsys):
    code = run_master(channel, "run", "--timeout", "0.3", "--duration", "1")
    err = capsys.readouterr().err
    assert code == master.EXIT_SILENT == 4
    assert f"node 1 is silent: no heartbeat within 0.3 s on virtual/{channel}" \
        in err


def test_faulted_drive_exits_5(channel, drive_factory, capsys):
    drive_factory(state=3, fault=2)
    assert run_master(channel, "enable", "--node", "1") == 5
    err = capsys.readouterr().err
    assert "Fault" in err and "Sensor" in err
    assert run_master(channel, "run", "--duration", "0.2") == 5
    assert "Fault (fault Sensor)" in capsys.readouterr().err


def test_param_write_refused_exits_6(channel, drive_factory, capsys):
    drive_factory(state=1, watchdog_s=None)
    code = run_master(channel, "param", "write", "kba", "0.5")
    assert code == master.EXIT_PARAM == 6
    assert "RefusedInState" in capsys.readouterr().err


def test_param_read_write_apply(channel, drive_factory, tmp_path, capsys):
    drive = drive_factory(refuse={PID["gamma"]: 2})
    assert run_master(channel, "param", "write", "l1", "13.96") == 0
    assert "write l1 (id 9): Ok, value 13.96 1/s" in capsys.readouterr().out
    assert run_master(channel, "param", "read", "33") == 0
    assert "read telemetry_hz (id 33): Ok, value 100 Hz" in \
        capsys.readouterr().out
    f = tmp_path / "gains.txt"
    f.write_text("# from epac-gains --emit master\nparam-write l2 0.6667\n\n"
                 "param-write k 100  # comment\n")
    assert run_master(channel, "param", "apply", str(f)) == 0
    assert abs(drive.params[PID["l2"]] - 0.6667) < 1e-6
    assert drive.params[PID["k"]] == 100.0
    ko = drive.params[PID["ko"]]
    f.write_text("param-write ko 10\nparam-write gamma 99\n")
    assert run_master(channel, "param", "apply", str(f)) == 6
    err = capsys.readouterr().err
    assert "gains.txt:2" in err and "nothing was applied" in err
    assert drive.params[PID["ko"]] == ko           # all or nothing: ko not written
    assert drive.commits[-2:] == [(0, 0), (2, 0)]  # Begin, then Abort
    assert drive.stage is None
    f.write_text("param-write nosuch 1\n")
    assert run_master(channel, "param", "apply", str(f)) == 2
    assert "gains.txt:1: unknown parameter" in capsys.readouterr().err


def test_negative_values_with_exponents(channel, drive_factory, capsys):
    # a negative number with an exponent is a value, not an option
    drive = drive_factory()
    assert run_master(channel, "param", "write", "l2", "-4e-1") == 0
    assert "write l2 (id 10): Ok, value -0.4" in capsys.readouterr().out
    assert abs(drive.params[PID["l2"]] + 0.4) < 1e-7
    assert run_master(channel, "param", "write", "l2", "-inf") == 2
    assert "must be finite, got '-inf'" in capsys.readouterr().err


def test_shutdown_is_bounded_on_a_bus_busier_than_the_master(channel):
    # the master read until the queue was empty, which a
    # flooded bus never is. Here a thread sends faster than the link reads
    # (a handler that takes 1 ms a frame): shutdown must end within its
    # bound and say what was left.
    from epac_tools.link import Link
    flood = can.Bus(interface="virtual", channel=channel)
    stop = threading.Event()

    def sender():                 # floods for 8 s at most (a master that reads
        msg = PROTO.encode("TelemetryA", 2, {"Seq": 1, "V": 0.0, "Vd": 0.0})
        end = time.monotonic() + 8.0  # until the queue is empty returns then)
        while not stop.is_set() and time.monotonic() < end:
            for _ in range(20):
                flood.send(msg)
            time.sleep(0.0005)
    link = Link(can.Bus(interface="virtual", channel=channel), PROTO, f"virtual/{channel}")
    link.handlers.append(lambda d: time.sleep(0.001))
    link.drain_s = 0.3
    thread = threading.Thread(target=sender, daemon=True)
    thread.start()
    try:
        link.start()
        # the link is reading the flood (and falling behind: its handler takes
        # 1 ms a frame, the sender puts tens of frames on the bus a ms)
        assert wait_until(lambda: link.rx_counts["TelemetryA"] > 0, timeout_s=30.0)
        t0 = time.monotonic()
        link.close()
        took = time.monotonic() - t0
    finally:
        stop.set()
        thread.join(2.0)
        flood.shutdown()
    # bound: the Notifier's stop (1 s) + the drain (0.3 s), generous slack
    assert took < 1.0 + 0.3 + 3.0, took
    assert link.unread is not None and link.drained > 0
    assert "frames were still arriving after 0.3 s of reading at shutdown" in link.unread
    assert "not counted and not in the log" in link.unread


def test_bad_bus_exits_3(capsys):
    # A socketcan interface that does not exist (or no AF_CAN at all):
    # python-can fails at once. (socketcand to a closed port would also give
    # exit 3, but python-can retries its connect for 10 s.)
    code = master.run(["-i", "socketcan", "-c", "epacnosuch0", "version"])
    err = capsys.readouterr().err
    assert code == master.EXIT_BUS == 3
    assert "cannot open the bus socketcan/epacnosuch0" in err
    assert master.run(["-i", "nosuch", "version"]) == 2


def test_bus_kwargs_before_the_sub_command(channel, drive_factory, capsys):
    drive_factory()
    code = master.run(["-i", "virtual", "-c", channel, "--bus-kwargs",
                       "rx_queue_size=0", "preserve_timestamps=False",
                       "version", "--node", "1"])
    assert code == 0, capsys.readouterr()


def test_state_commands_and_broadcast(channel, drive_factory, capsys):
    d1 = drive_factory(node=1, watchdog_s=None)
    d2 = drive_factory(node=2, watchdog_s=None, wait_for_peer=False)
    assert run_master(channel, "enable", "--node", "1") == 0
    assert d1.state == 1 and d2.state == 0
    assert run_master(channel, "estop", "--node", "63") == 0
    out = capsys.readouterr().out
    assert "confirmed by 2 node(s)" in out
    assert d1.state == 2 and d2.state == 2
    assert run_master(channel, "enable", "--node", "2") == 5
    assert "QuickStopActive" in capsys.readouterr().err
    assert run_master(channel, "clear", "--node", "63") == 0
    assert run_master(channel, "disable", "--node", "1") == 0
    assert d1.state == 0 and d2.state == 0
    assert run_master(channel, "enable", "--node", "63") == 2


def test_monitor_and_version(channel, drive_factory, capsys):
    drive_factory(telemetry_always=True, skip_seq=(5,))
    assert run_master(channel, "monitor", "--duration", "0.3") == 0
    out = capsys.readouterr().out
    assert "node 1 Heartbeat State=SwitchOnDisabled FaultCode=None" in out
    assert "node 1 TelemetryA Seq=0 V=0 Vd=0" in out
    assert "# node 1 TelemetryA: Seq gap 4->6 (1 missing)" in out
    assert run_master(channel, "version", "--node", "1") == 0
    assert "firmware 1.2.3, protocol 1, node id 1, numeric Float32, " \
           "device type 0x4550" in capsys.readouterr().out


def test_random_frames_on_a_heartbeat_id_are_not_shown_as_states(channel, drive_factory,
                                                                  capsys):
    # frames on node 5's heartbeat id with State 133 (cangen) are
    # not a drive's heartbeat: counted, never printed as a state
    drive_factory(telemetry_always=True)
    junk = can.Bus(interface="virtual", channel=channel)
    stop = threading.Event()

    def noise():
        while not stop.is_set():
            junk.send(can.Message(arbitration_id=(5 << 5) | 2, is_extended_id=False,
                                  data=bytes([133, 200, 1, 2, 3, 4, 5, 6])))
            time.sleep(0.01)
    thread = threading.Thread(target=noise, daemon=True)
    thread.start()
    try:
        assert run_master(channel, "monitor", "--node", "63", "--duration", "0.4",
                          "--no-telemetry") == 0
    finally:
        stop.set()
        thread.join(2.0)
        junk.shutdown()
    out = capsys.readouterr().out
    assert "node 1 Heartbeat State=SwitchOnDisabled" in out
    assert "node 5" not in out.split("# frames:")[0] and "?133" not in out
    assert "invalid heartbeats" in out.split("# frames:")[1]


def test_help_explains_units(capsys):
    assert master.run(["run", "--help"]) == 0
    text = capsys.readouterr().out
    assert "[m/s]" in text and "sine[:AMP[:OMEGA]]" in text and "Hz" in text


def test_sigterm_stops_with_disable(channel, drive_factory, tmp_path,
                                    capsys):
    import os
    import signal
    drive = drive_factory()
    js = tmp_path / "s.json"
    killer = threading.Timer(0.4, os.kill, (os.getpid(), signal.SIGTERM))
    killer.start()
    code = run_master(channel, "run", "--duration", "5", "--json", str(js))
    killer.join()
    assert code == 130, capsys.readouterr()
    doc = json.loads(js.read_text())
    assert doc["stop_reason"] == "interrupted"
    assert doc["final_state"]["state"] == "SwitchOnDisabled"
    # stopped early: some frames, far fewer than 5 s x 100 Hz (how many is
    # the machine's speed)
    assert 0 < doc["pacing"]["frames"] < 400
    assert drive.state == 0


def test_socketcan_receive_buffer_is_widened():
    """A SocketCAN bus gets a receive buffer of seconds (a Python master
    stalled by a loaded machine lost frames in the kernel's default half
    second); other interfaces are left alone and report None."""
    import os
    import socket

    from epac_tools import link

    class FakeSocketcan:
        def __init__(self):
            self.socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)

    bus = FakeSocketcan()
    before = bus.socket.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF)
    try:
        got = link.widen_rx_buffer(bus)
        assert got == bus.socket.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF)
        with open("/proc/sys/net/core/rmem_max") as f:
            rmem_max = int(f.read())
        # root (SO_RCVBUFFORCE) gets what it asked (the kernel doubles it for
        # its bookkeeping); without the capability rmem_max caps it
        assert got >= min(link.RX_BUFFER_BYTES, rmem_max)
        if os.geteuid() == 0:   # SO_RCVBUFFORCE passes rmem_max
            assert got >= link.RX_BUFFER_BYTES
        assert got > before or before >= link.RX_BUFFER_BYTES
    finally:
        bus.socket.close()
    vbus = virtual.VirtualBus(channel=f"x{uuid.uuid4().hex}")
    try:
        assert link.widen_rx_buffer(vbus) is None
    finally:
        vbus.shutdown()


def test_a_sent_frame_is_stamped_before_the_bus_can_answer_it(tmp_path):
    """A socketcand server (or a kernel) stamps an answer when it comes,
    which can be before the request's send returns on a loaded host: the
    request is stamped before it goes, so that a log never has an answer
    older than its request."""
    from epac_tools.link import Link
    channel = f"epac_{uuid.uuid4().hex[:8]}"
    bus = can.Bus(interface="virtual", channel=channel)
    arrived = []
    real_send = bus.send

    def send_then_stall(msg, timeout=None):
        real_send(msg, timeout)
        arrived.append(time.time())       # the far end has it: an answer's stamp
        time.sleep(0.005)                 # the sender is descheduled a while

    bus.send = send_then_stall
    link = Link(bus, PROTO, f"virtual/{channel}", log_path=str(tmp_path / "l.log"))
    try:
        msg = link.send("ParamRead", 2, {"ParamId": 32})
    finally:
        link.close()
    assert len(arrived) == 1 and msg.timestamp <= arrived[0]
    logged = [m for m in can.LogReader(str(tmp_path / "l.log"))]
    assert len(logged) == 1 and logged[0].timestamp <= arrived[0] + 1e-6
