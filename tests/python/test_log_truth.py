"""epac-log report tells the truth: loss is what the Seq counters
say, a timing pause is a pause with its length, a step the counters cannot
tell is said to be one; tracking counts the OperationEnabled stretches by
default, each with its figures; random frames on a heartbeat id are not
drive states. The batch reader gives the same frames as python-can's.

Every log is written here with python-can's CanutilsLogWriter from cantools
encodings, so each expected figure is known by construction."""
import math
import random
from pathlib import Path

import can
import cantools
import numpy as np
import pytest
from can.io.canutils import CanutilsLogWriter

from epac_tools import log as epac_log
from epac_tools.logio import Warnings, read_batches, read_frames
from epac_tools.logstats import Window

ROOT = Path(__file__).resolve().parents[2]
DB = cantools.database.load_file(str(ROOT / "firmware" / "protocol" / "epac.dbc"))
T0 = 1_700_000_000.0
MSG = {n: DB.get_message_by_name(n) for n in ("TelemetryA", "TelemetryB", "TelemetryC",
                                              "Heartbeat")}
ENABLED, DISABLED, FAULT = 1, 0, 3


def heartbeat(state, counter, fault=0):
    return MSG["Heartbeat"].encode({
        "State": state, "FaultCode": fault, "FlagRxRejected": 0, "FlagTxOverflow": 0,
        "FlagSaturated": 0, "FlagAdaptFrozen": 0, "FlagWatchdogOn": 1,
        "FlagParamRefused": 0, "FlagPortAlarm": 0, "FlagParamStoreBad": 0,
        "Counter": counter % 256, "RxErrorCount": 0,
        "TxOverflowCount": 0})


class Drive:
    """Writes what a drive sends: per sample TelemetryA/B/C (one Seq), a
    heartbeat every ``hb_every`` samples and at once on a state change (as
    the firmware does), through python-can's writer. ``clock(k)`` gives
    the log timestamp of sample k (pauses, jitter, bunching)."""

    def __init__(self, path, period=1e-3, hb_every=100, node=1):
        self.w = CanutilsLogWriter(str(path), channel="can0")
        self.period, self.hb_every, self.base = period, hb_every, node << 5
        self.counter = 0
        self.state = None

    def frame(self, t, cmd, data):
        self.w.on_message_received(can.Message(timestamp=t, arbitration_id=self.base | cmd,
                                               is_extended_id=False, data=data))

    def hb(self, t, state, fault=0):
        self.frame(t, 0x02, heartbeat(state, self.counter, fault))
        self.counter += 1
        self.state = state

    def run(self, n, state_at=lambda k: ENABLED, err_at=lambda k: 0.01, clock=None,
            drop=lambda k: False, first_hb=0):
        clock = clock or (lambda k: T0 + k * self.period)
        for k in range(n):
            t = clock(k)
            st = state_at(k)
            if k >= first_hb and (st != self.state or k % self.hb_every == 0):
                self.hb(t, st)                        # before the sample of its tick
            if drop(k):
                continue
            seq = k % 256
            vd = round(5.0 * math.sin(2 * math.pi * k / 400), 3)
            e = err_at(k)
            v = vd + (e if k % 2 else -e)
            self.frame(t + 1e-6, 0x08, MSG["TelemetryA"].encode({"Seq": seq, "V": v, "Vd": vd}))
            self.frame(t + 2e-6, 0x09, MSG["TelemetryB"].encode({"Seq": seq, "U": 10 * vd,
                                                                 "AlphaHat": 0.5}))
            self.frame(t + 3e-6, 0x0A, MSG["TelemetryC"].encode({"Seq": seq, "ZHat": 0.0,
                                                                 "Eo": 0.0}))
        self.w.stop()


def report(path, **kw):
    return epac_log.report_log(path, DB, warn=Warnings(stream=None), progress=False, **kw)


# ---------------------------------------------------------------------------
# defect 1: loss is what the counters say

def test_stall_without_loss_reports_zero_lost_and_a_pause(tmp_path):
    # first case: a 1 kHz batch log with 0.3 s added after t = 5 s.
    # Every Seq and heartbeat Counter is consecutive; the 0.3 s is longer than
    # a Seq wrap (256 ms) but the heartbeat Counter shows the drive's time was
    # not.
    log = tmp_path / "stall.log"
    Drive(log).run(10_000, clock=lambda k: T0 + k * 1e-3 + (0.3 if k >= 5000 else 0.0))
    r = report(log)
    tm = r["telemetry"]
    assert tm["frames_lost"] == 0 and tm["seq_gaps"] == 0 and tm["duplicates"] == 0
    assert r["heartbeat"]["counter_lost"] == 0
    pauses = tm["pauses"]
    assert pauses["count"] == 3                       # A, B and C
    assert {p["message"] for p in pauses["positions"]} == {"TelemetryA", "TelemetryB",
                                                           "TelemetryC"}
    for p in pauses["positions"]:
        assert p["t_s"] == pytest.approx(5.3, abs=1e-4)
        assert p["interval_s"] == pytest.approx(0.301, abs=1e-5)
        # the interval less the period measured over the batch (the 0.3 s in it)
        assert p["pause_s"] == pytest.approx(0.300, abs=2e-4)
        assert p["lost"] == 0
    assert pauses["longest_s"] == pytest.approx(0.301, abs=1e-5)
    assert tm["unresolved"]["count"] == 0
    assert tm["unresolved"]["resolved_by_heartbeat"] == 3
    assert tm["per_message"]["TelemetryA"]["period_s"] == pytest.approx(1e-3, rel=0.1)


def test_the_same_stall_without_heartbeats_is_said_to_be_unresolved(tmp_path):
    log = tmp_path / "stall-nohb.log"
    Drive(log).run(10_000, clock=lambda k: T0 + k * 1e-3 + (0.3 if k >= 5000 else 0.0),
                   first_hb=10**9)
    tm = report(log, window=Window(states=None))["telemetry"]
    assert tm["frames_lost"] == 0                     # still only what the counters say
    un = tm["unresolved"]
    assert un["count"] == 3 and un["resolved_by_heartbeat"] == 0
    for p in un["positions"]:
        # 0.301 s at 1 ms a sample: 1 step or 257; the counters say 1
        assert p["lost"] == 0 and p["lost_if_the_time_is_right"] == 256
    # the text says so
    out = tmp_path / "out.txt"
    with open(out, "w") as f:
        epac_log.print_report(epac_log._clean(report(log, window=Window(states=None))), f)
    text = out.read_text()
    assert "frames lost (by the Seq counters)" in text
    assert "3 Seq steps took longer than a full wrap" in text


def test_real_loss_is_counted_exactly(tmp_path):
    # 100 Hz telemetry; 1, 5 and 200 samples dropped (all of A, B, C): 206
    # lost per message by the counters, no pause, nothing unresolved
    log = tmp_path / "loss.log"
    dropped = {50} | set(range(120, 125)) | set(range(400, 600))
    Drive(log, period=0.01, hb_every=10).run(1000, drop=lambda k: k in dropped)
    r = report(log)
    tm = r["telemetry"]
    for name in ("TelemetryA", "TelemetryB", "TelemetryC"):
        pm = tm["per_message"][name]
        assert (pm["seq_gaps"], pm["frames_lost"]) == (3, 206), name
    assert tm["frames_lost"] == 3 * 206
    assert [(g["after_seq"], g["seq"], g["lost"]) for g in tm["gaps"]
            if g["message"] == "TelemetryA"] == [(49, 51, 1), (119, 125, 5),
                                                 (399 % 256, 600 % 256, 200)]
    assert tm["pauses"]["count"] == 0 and tm["unresolved"]["count"] == 0


def vm_clock(n, seed=7):
    """Log times of a live 1 kHz drive read by a loaded VM: each sample's own
    time jitters by +-0.4 ms, and the reader stamps them in bursts, every
    8..12 ms, 15 us apart within a burst."""
    rng = random.Random(seed)
    times, k, t = [], 0, T0
    while k < n:
        burst = rng.randint(8, 12)
        t += burst * 1e-3 + rng.uniform(-0.4e-3, 0.4e-3)
        for j in range(min(burst, n - k)):
            times.append(t + 15e-6 * j)
        k += burst
    return times


def test_jittery_live_log_with_every_seq_consecutive_loses_nothing(tmp_path):
    # second case: a complete live log (every Seq consecutive) from
    # a loaded VM; the old report refined its period from the 15 us steps
    # inside the bursts and counted every burst gap as whole wraps lost
    times = vm_clock(20_000)
    log = tmp_path / "vm.log"
    Drive(log).run(len(times), clock=lambda k: times[k])
    tm = report(log)["telemetry"]
    assert tm["frames"] == 3 * 20_000
    assert tm["frames_lost"] == 0 and tm["seq_gaps"] == 0
    assert tm["unresolved"]["count"] == 0 and tm["pauses"]["count"] == 0
    assert tm["per_message"]["TelemetryA"]["period_s"] == pytest.approx(1e-3, rel=0.02)


def test_bunched_candump_timestamps_never_lose_more_than_was_sent(tmp_path):
    # third case: candump stamped 64 frames 1 us apart, then
    # jumped 64 ms (a reader that wakes up rarely): the period the old
    # report refined was tiny, and it counted more frames lost than were
    # ever sent
    log = tmp_path / "bunched.log"
    Drive(log).run(30_000, clock=lambda k: T0 + (k // 64) * 0.064 + (k % 64) * 1e-6)
    r = report(log)
    tm = r["telemetry"]
    assert tm["frames"] == 90_000
    assert tm["frames_lost"] == 0 and tm["seq_gaps"] == 0
    assert tm["unresolved"]["count"] == 0
    # the 64 ms jumps are the logger's pauses, not loss
    assert tm["pauses"]["count"] == 3 * (30_000 // 64)
    assert tm["per_message"]["TelemetryA"]["period_s"] == pytest.approx(1e-3, rel=0.02)


# ---------------------------------------------------------------------------
# defect 2: tracking counts OperationEnabled stretches

def states_log(path):
    """1 kHz, 6 s: disabled (V = 0), enabled 1..2.5 s (|e| = 0.01), fault
    2.5..3.5 s (V = 0), disabled, enabled 4..6 s (|e| = 0.02). The first 50
    samples come before the first heartbeat (state unknown)."""
    def state_at(k):
        if 1000 <= k < 2500:
            return ENABLED
        if 2500 <= k < 3500:
            return FAULT
        if 4000 <= k:
            return ENABLED
        return DISABLED

    def err_at(k):
        st = state_at(k)
        return 0.01 if (st == ENABLED and k < 2500) else 0.02 if st == ENABLED else 3.0
    Drive(path).run(6000, state_at=state_at, err_at=err_at, first_hb=50)
    return path


def test_disabled_stretches_are_left_out_by_default(tmp_path):
    log = states_log(tmp_path / "states.log")
    r = report(log)
    tr = r["tracking"]
    assert tr["states"] == ["OperationEnabled"]
    assert tr["samples"] == 1500 + 2000
    expect = math.sqrt((1500 * 0.01 ** 2 + 2000 * 0.02 ** 2) / 3500)
    assert tr["rms_error_m_per_s"] == pytest.approx(expect, abs=2e-6)
    assert tr["max_error_m_per_s"] == pytest.approx(0.02, abs=2e-6)
    # left out: the other states' samples and the 50 before the first heartbeat
    assert tr["samples_in_other_states"] == 6000 - 3500
    assert tr["stretch_count"] == 2
    s1, s2 = tr["stretches"]
    assert (s1["start_t_s"], s1["end_t_s"]) == pytest.approx((1.0, 2.5), abs=1e-6)
    assert s1["samples"] == 1500 and s1["rms_error_m_per_s"] == pytest.approx(0.01, abs=2e-6)
    assert s2["start_t_s"] == pytest.approx(4.0, abs=1e-6) and s2["end_t_s"] is None
    assert s2["samples"] == 2000 and s2["rms_error_m_per_s"] == pytest.approx(0.02, abs=2e-6)
    # the figures of every sample, as before, with --state any
    a = report(log, window=Window(states=None))["tracking"]
    assert a["samples"] == 6000 and a["rms_error_m_per_s"] > 1.0
    assert a["stretches"] == []


def test_state_filter_and_t_end_on_the_command_line(tmp_path, capsys):
    log = states_log(tmp_path / "states.log")
    assert epac_log.main(["report", str(log), "--t-end", "1.9995", "--json", "-", "-q"]) == 0
    import json
    r = json.loads(capsys.readouterr().out)
    assert r["tracking"]["samples"] == 1000                      # t in [1.0, 1.999]
    assert r["tracking"]["t_end_s"] == 1.9995
    assert epac_log.main(["report", str(log), "--state", "Fault,SwitchOnDisabled",
                          "-q"]) == 0
    out = capsys.readouterr().out
    assert "while Fault or SwitchOnDisabled" in out
    assert "(2450 samples" in out                               # 950 + 1000 + 500
    # a stretch per state, with its own figures
    assert "SwitchOnDisabled 0.0500 s .. 1.0000 s: RMS 3 m/s, max 3 m/s (950 samples)" in out
    assert "Fault 2.5000 s .. 3.5000 s: RMS 3 m/s, max 3 m/s (1000 samples)" in out
    assert "SwitchOnDisabled 3.5000 s .. 4.0000 s" in out
    assert epac_log.main(["report", str(log), "--state", "Enabled"]) == 2
    assert "--state: unknown state 'Enabled'" in capsys.readouterr().err
    assert epac_log.main(["report", str(log), "--t-start", "3", "--t-end", "2"]) == 2
    assert "--t-end (2 s) must not be before --t-start (3 s)" in capsys.readouterr().err


def test_random_frames_on_a_heartbeat_id_are_not_drive_states(tmp_path):
    log = tmp_path / "random.log"
    w = CanutilsLogWriter(str(log), channel="can0")
    rng = random.Random(3)
    for k in range(200):
        t = T0 + k * 0.01
        w.on_message_received(can.Message(timestamp=t, arbitration_id=0x022,
                                          is_extended_id=False, data=heartbeat(1, k)))
        data = bytes([133, rng.randrange(6, 256)] + [rng.randrange(256) for _ in range(6)])
        w.on_message_received(can.Message(timestamp=t + 1e-4, arbitration_id=(5 << 5) | 2,
                                          is_extended_id=False, data=data))
    w.stop()
    warn = Warnings(stream=None)
    r = epac_log.report_log(log, DB, warn=warn, progress=False)
    assert r["nodes_seen"] == [1] and r["node"] == 1
    assert r["invalid_heartbeats"] == [{"node": 5, "count": 200}]
    assert all("unknown(" not in s["name"] for s in r["states"])
    assert warn.count == 20                  # the first 20 are warned about, all counted
    assert "node 5 Heartbeat State = 133" in warn.first[0]
    assert "not a drive's heartbeat" in warn.first[0]
    r5 = epac_log.report_log(log, DB, node=5, warn=Warnings(stream=None), progress=False)
    assert r5["states"] == [] and r5["heartbeat"]["count"] == 0
    assert r5["heartbeat"]["invalid"] == 200


# ---------------------------------------------------------------------------
# the batch reader gives python-can's frames

def _same_frames(path):
    w1, w2 = Warnings(stream=None), Warnings(stream=None)
    ref = list(read_frames(path, warn=w1, progress=False))
    got = [(b, i) for b in read_batches(path, warn=w2, progress=False, size=7)
           for i in range(len(b))]
    assert len(got) == len(ref)
    for (b, i), (m, where) in zip(got, ref):
        assert b.where_text(i) == where
        assert b.t[i] == m.timestamp
        assert bool(b.err[i]) == m.is_error_frame
        if m.is_error_frame:
            continue
        assert (int(b.arb[i]), bool(b.ext[i]), bool(b.rtr[i]), bool(b.fd[i])) == \
            (m.arbitration_id, m.is_extended_id, m.is_remote_frame, m.is_fd)
        assert int(b.dlc[i]) == (m.dlc if m.is_remote_frame else len(m.data))
        assert bytes(b.data[i][:min(8, len(m.data))]) == bytes(m.data[:8])
        assert not np.any(b.data[i][len(m.data):])
    assert w1.first == w2.first and w1.count == w2.count
    return len(ref), w1.count


def test_batches_are_python_cans_frames(tmp_path):
    rng = random.Random(11)
    msgs = []
    for k in range(400):
        t = T0 + k * 0.000731
        ext = k % 5 == 0
        data = bytes(rng.randrange(256) for _ in range(k % 9))
        msgs.append(can.Message(timestamp=t, arbitration_id=rng.randrange(1 << (29 if ext else 11)),
                                is_extended_id=ext, data=data, is_rx=bool(k % 3)))
        if k % 50 == 0:
            msgs.append(can.Message(timestamp=t, arbitration_id=0x123, is_extended_id=False,
                                    is_remote_frame=True, dlc=k % 9))
            msgs.append(can.Message(timestamp=t, is_error_frame=True))
            msgs.append(can.Message(timestamp=t, arbitration_id=0x124, is_extended_id=False,
                                    is_fd=True, data=bytes(range(12))))
    src = tmp_path / "all.log"
    w = CanutilsLogWriter(str(src), channel="can0")
    for m in msgs:
        w.on_message_received(m)
    w.stop()
    assert _same_frames(src) == (len(msgs), 0)
    # the same with damaged lines (each block with one goes line by line)
    lines = src.read_text().splitlines()
    lines.insert(3, "this is not a candump line")
    lines.insert(30, "(1700000000.5) can0 028#01020")
    lines.insert(31, "")
    lines.insert(90, " (1700000000.6) can0 028#0102")
    src.write_text("\n".join(lines) + "\n")
    assert _same_frames(src) == (len(msgs), 3)
    # SIL-style lines without the direction flag, and .asc, .blf
    sil = tmp_path / "sil.log"
    sil.write_text("".join(f"({k * 1e-3:017.6f}) inproc0 0{0x28 + k % 3:02X}#"
                           f"{k % 256:02X}0000803F00E803\n" for k in range(100)))
    assert _same_frames(sil) == (100, 0)
    for suffix in (".asc", ".blf"):
        other = tmp_path / f"all{suffix}"
        assert epac_log.main(["convert", str(tmp_path / "all.log"), str(other), "-q"]) == 0
        _same_frames(other)
