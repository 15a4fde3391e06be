"""epac-log takes the drive's state of each telemetry sample from the
sample's own TelemetryD (protocol 4), else from the master's Command frames
between the heartbeats (older firmware, other masters), and only as a last
resort from the last heartbeat; the tracking figures count OperationEnabled
samples only (a Stopping ramp no longer tracks v_d).

The bug these tests pin: a Disable between two heartbeats.  Taking each
sample's state from the last heartbeat, the report counted the samples
between the Disable and the next heartbeat as enabled, with the errors of a
plant coasting away from v_d (RMS 0.40 m/s where the SIL measured 0.06).

Every log is written here with python-can's CanutilsLogWriter from cantools
encodings, so each expected figure is known by construction: 100 Hz
samples, a periodic heartbeat every 100 ms and none at the state changes
(the drive's extra heartbeat on a state change is lost, or the firmware is
older than protocol 2), |V - Vd| = 0.01 m/s while enabled, errors of a
coasting plant (0.5 m/s and more) after the Disable."""
import csv
import json
import math
from pathlib import Path

import can
import cantools
import numpy as np
import pytest
from can.io.canutils import CanutilsLogWriter

from epac_tools import log as epac_log
from epac_tools.logio import Warnings, read_batches
from epac_tools.logreport import LogReport
from epac_tools.logstate import (SOURCE_COMMANDS, SOURCE_D, SOURCE_HEARTBEAT, StateTimeline,
                                 command_state, join_seq)
from epac_tools.logstats import Window

ROOT = Path(__file__).resolve().parents[2]
DB = cantools.database.load_file(str(ROOT / "firmware" / "protocol" / "epac.dbc"))
T0 = 1_700_000_000.0
PERIOD = 0.01                 # telemetry, s
DISABLED, ENABLED, QUICKSTOP, FAULT, STOPPING = 0, 1, 2, 3, 4
ENABLE, DISABLE, CLEAR, ESTOP = 1, 2, 3, 4
E_ON = 0.01                   # |V - Vd| while enabled, m/s
ERR_TOL = 2e-6                # float32 V, Vd in 1e-5 steps
K_ENABLE = 50                 # the Enable comes 2 ms before sample 50 (t = 0.498 s)
K_DISABLE = 213               # the Disable 2 ms before sample 213 (t = 2.128 s): heartbeats
                              # at 2.1005 and 2.2005 s, 8 samples between it and the next
HB_LATE = 8                   # samples 213..220, enabled by the last heartbeat's State
N = 300


def enc(name, **signals):
    return DB.get_message_by_name(name).encode(signals)


def heartbeat(state, counter, fault=0):
    return enc("Heartbeat", State=state, FaultCode=fault, FlagRxRejected=0, FlagTxOverflow=0,
               FlagSaturated=0, FlagAdaptFrozen=0, FlagWatchdogOn=1, FlagParamRefused=0,
               FlagPortAlarm=0, FlagParamStoreBad=0, Counter=counter % 256,
               RxErrorCount=0, TxOverflowCount=0)


class Bus:
    """Writes a drive's and a master's frames, in log order."""

    def __init__(self, path, node=1):
        self.w = CanutilsLogWriter(str(path), channel="can0")
        self.node = node
        self.counter = 0

    def frame(self, t, cmd, data, node=None):
        node = self.node if node is None else node
        self.w.on_message_received(can.Message(timestamp=T0 + t,
                                               arbitration_id=(node << 5) | cmd,
                                               is_extended_id=False, data=data))

    def hb(self, t, state, fault=0):
        self.frame(t, 0x02, heartbeat(state, self.counter, fault))
        self.counter += 1

    def command(self, t, code, node=None):
        self.frame(t, 0x00, enc("Command", Command=code), node=node)

    def sample(self, t, k, v, vd, state=None, pos=None):
        """TelemetryA, B, C (and D when ``state`` is given) of sample k."""
        seq = k % 256
        self.frame(t + 1e-6, 0x08, enc("TelemetryA", Seq=seq, V=v, Vd=vd))
        self.frame(t + 2e-6, 0x09, enc("TelemetryB", Seq=seq, U=10.0 * vd, AlphaHat=0.5))
        self.frame(t + 3e-6, 0x0A, enc("TelemetryC", Seq=seq, ZHat=0.0, Eo=0.0))
        if state is not None:
            self.frame(t + 4e-6, 0x10, enc(
                "TelemetryD", Seq=seq, State=state, FaultCode=0, FlagSaturated=0,
                FlagModelBad=0, FlagTravelBrake=0, FlagSetpointLimited=int(state == STOPPING),
                FlagPositionValid=int(pos is not None),
                Position=0.0 if pos is None else pos))

    def close(self):
        self.w.stop()


def drive_state(k, stopping=0):
    """The drive's state at sample k: enabled from K_ENABLE, then (after
    ``stopping`` samples of a Stopping ramp) disabled from K_DISABLE."""
    if k < K_ENABLE:
        return DISABLED
    if k < K_DISABLE:
        return ENABLED
    if k < K_DISABLE + stopping:
        return STOPPING
    return DISABLED


def run_log(path, telemetry_d=True, commands=True, stopping=0, lost_d=(), stop_code=DISABLE,
            broadcast_stop=False, other_node_disable=False):
    """A run: disabled, Enable, enabled, Disable (or ``stop_code``) between
    heartbeats, the plant coasting. Heartbeats every 100 ms only."""
    bus = Bus(path)
    for k in range(N):
        t = k * PERIOD
        if commands and k == K_ENABLE:
            bus.command(t - 0.002, ENABLE)
        if other_node_disable and k == K_ENABLE + 20:
            bus.command(t - 0.002, DISABLE, node=2)        # another node's: no effect
        if commands and k == K_DISABLE:
            bus.command(t - 0.002, stop_code, node=63 if broadcast_stop else None)
        st = drive_state(k, stopping)
        if st == QUICKSTOP or (stop_code == ESTOP and k >= K_DISABLE):
            st = QUICKSTOP
        vd = round(1.0 + 0.5 * math.sin(2 * math.pi * k / 100), 4) if k >= K_ENABLE else 0.0
        if k < K_ENABLE:
            v = 0.0
        elif k < K_DISABLE:
            v = vd + (E_ON if k % 2 else -E_ON)
        elif k < K_DISABLE + stopping:
            v = vd - 0.3                                    # the ramp's v_d is not v_d
        else:
            v = vd - 0.5 - 0.1 * (k - K_DISABLE)            # coasting away
        bus.sample(t, k, v, vd, state=st if telemetry_d and k not in lost_d else None,
                   pos=0.001 * k)
        if k % 10 == 0:
            bus.hb(t + 5e-4, st)
    bus.close()
    return path


def report(path, **window):
    return epac_log.report_log(path, DB, window=Window(**window), warn=Warnings(stream=None),
                               progress=False)


def rms_of(errors):
    return math.sqrt(sum(e * e for e in errors) / len(errors))


ENABLED_SAMPLES = K_DISABLE - K_ENABLE           # samples 50..212


# ---------------------------------------------------------------------------
# the rule, piece by piece

def test_command_state_follows_the_drive_state_machine():
    assert command_state(DISABLED, ENABLE) == ENABLED
    assert command_state(None, ENABLE) == ENABLED
    for refused in (FAULT, QUICKSTOP, STOPPING):
        assert command_state(refused, ENABLE) == refused
    assert command_state(ENABLED, DISABLE) == DISABLED
    assert command_state(None, DISABLE) == DISABLED
    assert command_state(STOPPING, DISABLE) == STOPPING        # the stop goes on
    assert command_state(FAULT, DISABLE) == FAULT
    assert command_state(FAULT, CLEAR) == DISABLED
    assert command_state(QUICKSTOP, CLEAR) == DISABLED
    assert command_state(ENABLED, CLEAR) == ENABLED
    for st in (None, DISABLED, ENABLED, FAULT, STOPPING):
        assert command_state(st, ESTOP) == QUICKSTOP
    assert command_state(ENABLED, 99) == ENABLED
    tl = StateTimeline()
    tl.heartbeat(DISABLED)
    tl.command(ENABLE)
    assert tl.state == ENABLED
    tl.heartbeat(FAULT)                      # the drive's word wins
    assert tl.state == FAULT
    off = StateTimeline(use_commands=False)
    off.heartbeat(ENABLED)
    off.command(DISABLE)
    assert off.state == ENABLED and off.commands == 0


def test_join_pairs_each_telemetry_a_with_its_telemetry_d():
    # positions of A and D frames, D of the second sample lost
    a_pos, a_seq = np.array([0, 4, 8, 12]), np.array([10, 11, 12, 13])
    d_pos, d_seq = np.array([3, 11, 15]), np.array([10, 12, 13])
    assert join_seq(a_pos, a_seq, d_pos, d_seq).tolist() == [0, -1, 1, 2]
    assert join_seq(a_pos, a_seq, d_pos[:0], d_seq[:0]).tolist() == [-1] * 4


def test_state_constants_are_the_dbcs():
    from epac_tools import protocol as p
    hb = DB.get_message_by_name("Heartbeat").get_signal_by_name("State").choices
    d = DB.get_message_by_name("TelemetryD").get_signal_by_name("State").choices
    names = {int(k): str(v) for k, v in hb.items()}
    assert names == {int(k): str(v) for k, v in d.items()}
    assert names == {p.STATE_DISABLED: "SwitchOnDisabled", p.STATE_ENABLED: "OperationEnabled",
                     p.STATE_QUICKSTOP: "QuickStopActive", p.STATE_FAULT: "Fault",
                     p.STATE_STOPPING: "Stopping"}
    cmds = {int(k): str(v) for k, v in
            DB.get_message_by_name("Command").get_signal_by_name("Command").choices.items()}
    assert cmds == {p.CMD_ENABLE: "Enable", p.CMD_DISABLE: "Disable",
                    p.CMD_CLEAR_FAULT: "ClearFault", p.CMD_EMERGENCY_STOP: "EmergencyStop"}
    assert p.SAMPLE_NAMES == ("TelemetryA", "TelemetryB", "TelemetryC", "TelemetryD")


# ---------------------------------------------------------------------------
# the report

def test_telemetryd_leaves_out_the_samples_after_a_disable_between_heartbeats(tmp_path):
    log = run_log(tmp_path / "d.log")
    tr = report(log)["tracking"]
    # exactly the enabled samples (the old rule: 8 coasting samples more, up
    # to the heartbeat at 2.2005 s, and the first enabled one less)
    assert tr["samples"] == ENABLED_SAMPLES
    assert tr["rms_error_m_per_s"] == pytest.approx(E_ON, abs=ERR_TOL)
    assert tr["max_error_m_per_s"] == pytest.approx(E_ON, abs=ERR_TOL)
    assert tr["state_source"] == SOURCE_D
    assert tr["state_sources"] == {SOURCE_D: N}
    assert tr["stretch_count"] == 1
    s = tr["stretches"][0]
    assert s["start_t_s"] == pytest.approx(0.5, abs=1e-5)
    assert s["end_t_s"] == pytest.approx(2.13, abs=1e-5)       # the first disabled sample
    assert tr["samples_by_state"] == {"SwitchOnDisabled": N - ENABLED_SAMPLES,
                                      "OperationEnabled": ENABLED_SAMPLES}
    # the report says where the states came from
    # the same log through the heartbeats alone: the defect, for reference
    old = report(log, state_source="heartbeat")["tracking"]
    assert old["state_source"] == SOURCE_HEARTBEAT
    assert old["samples"] == ENABLED_SAMPLES - 1 + HB_LATE
    assert old["rms_error_m_per_s"] > 10 * E_ON


def test_older_firmware_state_from_the_command_frames(tmp_path):
    log = run_log(tmp_path / "p3.log", telemetry_d=False, other_node_disable=True)
    r = report(log)
    tr = r["tracking"]
    assert tr["state_source"] == SOURCE_COMMANDS
    assert tr["command_frames"] == 2                           # node 2's is not ours
    assert tr["samples"] == ENABLED_SAMPLES
    assert tr["rms_error_m_per_s"] == pytest.approx(E_ON, abs=ERR_TOL)
    s = tr["stretches"][0]
    assert (s["start_t_s"], s["end_t_s"]) == pytest.approx((0.5, 2.13), abs=1e-5)
    assert r["axis"]["samples"] == 0
    # the per-sample states: disabled, enabled at the Enable, disabled at the Disable
    # (sample 0 comes before the first heartbeat: unknown)
    assert [(c["name"], c["source"]) for c in r["sample_states"]] == [
        ("unknown", "unknown"), ("SwitchOnDisabled", SOURCE_HEARTBEAT),
        ("OperationEnabled", SOURCE_COMMANDS), ("SwitchOnDisabled", SOURCE_COMMANDS)]
    # the heartbeats keep their own list, as they show it
    assert [x["t_s"] for x in r["states"]] == pytest.approx([5e-4, 0.5005, 2.2005], abs=1e-5)
    # without the Command frames (a log of the drive's frames only): the
    # heartbeat fallback, which says so
    bare = run_log(tmp_path / "bare.log", telemetry_d=False, commands=False)
    old = report(bare)["tracking"]
    assert old["state_source"] == SOURCE_HEARTBEAT and old["command_frames"] == 0
    assert old["samples"] == ENABLED_SAMPLES - 1 + HB_LATE
    assert old["rms_error_m_per_s"] > 10 * E_ON


def test_a_broadcast_emergency_stop_ends_the_stretch(tmp_path):
    log = run_log(tmp_path / "estop.log", telemetry_d=False, stop_code=ESTOP,
                  broadcast_stop=True)
    tr = report(log)["tracking"]
    assert tr["state_source"] == SOURCE_COMMANDS
    assert tr["samples"] == ENABLED_SAMPLES
    assert tr["rms_error_m_per_s"] == pytest.approx(E_ON, abs=ERR_TOL)


def test_a_stopping_sample_is_left_out_and_the_report_says_so(tmp_path, capsys):
    log = run_log(tmp_path / "stop.log", stopping=20)
    tr = report(log)["tracking"]
    assert tr["samples"] == ENABLED_SAMPLES
    assert tr["rms_error_m_per_s"] == pytest.approx(E_ON, abs=ERR_TOL)
    assert tr["stopping_left_out"] == 20
    assert tr["samples_by_state"]["Stopping"] == 20
    assert epac_log.main(["report", str(log), "-q"]) == 0
    out = capsys.readouterr().out
    assert "Stopping (a stop ramp that no longer tracks v_d) is left out: 20 samples" in out
    assert "state per sample from TelemetryD (each sample's own State)" in out
    assert "2.1300 s Stopping, 2.3300 s SwitchOnDisabled" in out
    # asked for, the ramp is counted: its own stretch
    both = report(log, states=(ENABLED, STOPPING))["tracking"]
    assert both["samples"] == ENABLED_SAMPLES + 20
    assert [s["name"] for s in both["stretches"]] == ["OperationEnabled", "Stopping"]
    assert both["stretches"][1]["rms_error_m_per_s"] == pytest.approx(0.3, abs=ERR_TOL)


def test_a_sample_whose_telemetryd_is_lost_takes_the_command_frames_state(tmp_path):
    # the D frames of the first disabled samples and of two enabled ones are lost
    lost = (100, 101, K_DISABLE, K_DISABLE + 1)
    log = run_log(tmp_path / "lost.log", lost_d=lost)
    r = report(log)
    tr = r["tracking"]
    assert tr["samples"] == ENABLED_SAMPLES
    assert tr["rms_error_m_per_s"] == pytest.approx(E_ON, abs=ERR_TOL)
    assert tr["state_sources"] == {SOURCE_D: N - 4, SOURCE_COMMANDS: 4}
    assert tr["state_source"] == f"{SOURCE_D} + {SOURCE_COMMANDS}"
    assert r["telemetry"]["per_message"]["TelemetryD"]["frames_lost"] == 4
    assert r["telemetry"]["per_message"]["TelemetryA"]["frames_lost"] == 0


def _same(a, b, path="") -> None:
    """Equal, floats to 1e-12 relative (sums in another order)."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), path
        for k in a:
            _same(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f"{path}[{i}]")
    elif isinstance(a, float):
        assert b == pytest.approx(a, rel=1e-12), path
    else:
        assert a == b, path


def test_batches_cut_between_a_sample_and_its_telemetryd(tmp_path):
    log = run_log(tmp_path / "b.log", stopping=5, lost_d=(150,))
    ref = report(log)
    for size in (3, 5, 7, 64):
        rep = LogReport(DB, window=Window(), warn=None)
        for batch in read_batches(log, warn=Warnings(stream=None), progress=False, size=size):
            rep.add_batch(batch)
        got = rep.result()
        _same(got["tracking"], ref["tracking"], f"size {size}")
        _same(got["sample_states"], ref["sample_states"], f"size {size}")


def test_exclude_leaves_out_intervals(tmp_path, capsys):
    log = run_log(tmp_path / "x.log")
    tr = report(log, exclude=((0.995, 1.495), (1.995, 2.045)))["tracking"]
    # samples 100..149 and 200..204 are left out of the 163 enabled ones
    assert tr["samples"] == ENABLED_SAMPLES - 50 - 5
    assert epac_log.main(["report", str(log), "--exclude", "0.995:1.495,1.995:2.045",
                          "--json", "-", "-q"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["tracking"]["samples"] == ENABLED_SAMPLES - 55
    assert r["tracking"]["exclude"] == [[0.995, 1.495], [1.995, 2.045]]
    assert epac_log.main(["report", str(log), "--exclude", "2:1"]) == 2
    assert "--exclude: '2:1': T0 < T1" in capsys.readouterr().err
    assert epac_log.main(["report", str(log), "--exclude", "x"]) == 2
    assert "--exclude: 'x' is not T0:T1" in capsys.readouterr().err


def test_state_source_option_and_its_words(tmp_path, capsys):
    log = run_log(tmp_path / "d.log")
    assert epac_log.main(["report", str(log), "--state-source", "commands", "-q"]) == 0
    out = capsys.readouterr().out
    assert "state per sample from Command frames" in out
    assert "(--state-source commands: TelemetryD ignored)" in out
    assert f"({ENABLED_SAMPLES} samples" in out
    assert epac_log.main(["report", str(log), "--state-source", "heartbeat", "-q"]) == 0
    out = capsys.readouterr().out
    assert "state per sample from heartbeat fallback" in out
    assert f"({ENABLED_SAMPLES - 1 + HB_LATE} samples" in out


# ---------------------------------------------------------------------------
# decode and plot

def _samples_csv(log, tmp_path, name):
    out = tmp_path / name
    assert epac_log.main(["decode", str(log), "-o", str(out), "-q"]) == 0
    with open(out / "samples.csv", newline="") as f:
        return list(csv.DictReader(f))


def test_decode_writes_position_and_state_per_sample(tmp_path, capsys):
    rows = _samples_csv(run_log(tmp_path / "d.log", stopping=3, lost_d=(100,)), tmp_path, "d")
    assert "samples                 300  (state from TelemetryD 299, Command frames 1)" \
        in capsys.readouterr().out
    assert len(rows) == N
    assert [int(r["seq"]) for r in rows] == [k % 256 for k in range(N)]
    by_k = {k: r for k, r in enumerate(rows)}
    assert by_k[K_ENABLE - 1]["state_name"] == "SwitchOnDisabled"
    assert by_k[K_ENABLE]["state_name"] == "OperationEnabled"
    assert by_k[K_DISABLE]["state_name"] == "Stopping"
    assert by_k[K_DISABLE + 3]["state_name"] == "SwitchOnDisabled"
    assert {r["state_source"] for k, r in by_k.items() if k != 100} == {SOURCE_D}
    assert by_k[100]["state_source"] == SOURCE_COMMANDS and by_k[100]["State"] == "1"
    assert by_k[100]["Position"] == ""                          # its TelemetryD is lost
    assert float(by_k[120]["Position"]) == pytest.approx(0.12, abs=1e-6)
    assert by_k[120]["PositionValid"] == "1"
    assert float(by_k[120]["V"]) - float(by_k[120]["Vd"]) == pytest.approx(-E_ON, abs=ERR_TOL)
    old = _samples_csv(run_log(tmp_path / "p3.log", telemetry_d=False), tmp_path, "p3")
    # sample 0 before the first heartbeat, then the heartbeats, from the
    # Enable on the Command frames
    assert [r["state_source"] for r in old[:K_ENABLE]] == \
        ["unknown"] + [SOURCE_HEARTBEAT] * (K_ENABLE - 1)
    assert {r["state_source"] for r in old[K_ENABLE:]} == {SOURCE_COMMANDS}
    states = [int(r["State"]) for r in old]
    assert states == [-1] + [DISABLED] * (K_ENABLE - 1) + [ENABLED] * ENABLED_SAMPLES + \
        [DISABLED] * (N - K_DISABLE)


def test_plot_shades_the_per_sample_states_and_draws_the_position(tmp_path, capsys):
    from epac_tools.logplot import series_from_log
    s = series_from_log(run_log(tmp_path / "d.log", stopping=20), DB,
                        warn=Warnings(stream=None), progress=False)
    assert s["states_source"] == SOURCE_D
    assert [st for _, st in s["states"]] == [DISABLED, ENABLED, STOPPING, DISABLED]
    assert [t for t, _ in s["states"]] == pytest.approx([0.0, 0.5, 2.13, 2.33], abs=1e-5)
    assert len(s["tD"]) == N and s["pos"][120] == pytest.approx(0.12, abs=1e-6)
    s = series_from_log(run_log(tmp_path / "p3.log", telemetry_d=False), DB,
                        warn=Warnings(stream=None), progress=False)
    assert s["states_source"] == SOURCE_COMMANDS
    assert [st for _, st in s["states"]] == [DISABLED, ENABLED, DISABLED]
    assert [t for t, _ in s["states"]] == pytest.approx([5e-4, 0.498, 2.128], abs=1e-5)
    assert epac_log.main(["plot", str(tmp_path / "d.log"), "-o", str(tmp_path / "f"),
                          "-q"]) == 0
    names = {Path(x).name for x in capsys.readouterr().out.split()}
    assert "position.png" in names
