"""epac-log: decoding, report figures, Seq gaps, corrupt lines, ids, format
round trips, bus load, streaming memory, plots and CLI errors.

Every log is generated here with python-can writers and cantools encoding,
so each expected figure is known by construction."""
import gzip
import json
import math
import subprocess
import tracemalloc
from pathlib import Path

import can
import cantools
import numpy as np
import pytest
from can.io.canutils import CanutilsLogWriter

from epac_tools import log as epac_log
from epac_tools import logio
from epac_tools.logio import Warnings, convert, read_frames
from epac_tools.logstats import STUFFING_MODES, Window, crc15_rows, frame_bits_array
from epac_tools.protocol import Decoder, load_dbc
from epac_tools.seq import samples_between

ROOT = Path(__file__).resolve().parents[2]
DBC = ROOT / "firmware" / "protocol" / "epac.dbc"
SIL = ROOT / "build" / "bin" / "epac-sil"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
T0 = 1_700_000_000.0       # epoch start of the generated logs, s
PERIOD = 0.01              # telemetry period, s (100 Hz)
TRACK_ERR = 0.01           # |V - Vd| built into the telemetry, m/s
TIME_TOL = 2e-6            # timestamp tolerance of the text formats (1 us), s
ERR_TOL = 2e-6             # float32 V and 1e-5 Vd quantisation, m/s


@pytest.fixture(scope="module")
def db():
    return cantools.database.load_file(str(DBC))


def hb_data(db, state, fault, counter):
    return db.get_message_by_name("Heartbeat").encode({
        "State": state, "FaultCode": fault, "FlagRxRejected": 0, "FlagTxOverflow": 0,
        "FlagSaturated": 0, "FlagAdaptFrozen": 0, "FlagWatchdogOn": 1,
        "FlagParamRefused": 0, "FlagPortAlarm": 0, "FlagParamStoreBad": 0,
        "Counter": counter % 256, "RxErrorCount": 0,
        "TxOverflowCount": 0})


def state_at(k):
    """(State, FaultCode) of the generated drive at sample k: disabled, then
    enabled from sample 100, then a Watchdog fault from sample 400."""
    if k < 100:
        return 0, 0
    if k < 400:
        return 1, 0
    return 3, 1


def make_log(path, db, n=600, node=1, drop=(), drop_messages=("A", "B", "C"),
             err=TRACK_ERR, t0=T0, heartbeats=True, extra=(), bad=None):
    """Telemetry of n samples at 100 Hz (V = Vd +/- err alternately),
    heartbeats every 10 samples; samples in `drop` are left out of the
    messages in drop_messages. extra: more can.Message objects, appended.
    bad: {sample: {signal: value}} overrides (e.g. V = nan) of float32
    signals, encoded without range checks."""
    a, b, c = (db.get_message_by_name(f"Telemetry{x}") for x in "ABC")
    base = node << 5
    drop = set(drop)
    writer = CanutilsLogWriter(str(path), channel="can0")
    for k in range(n):
        t = t0 + k * PERIOD
        seq = k % 256
        vd = round(10.0 * math.sin(2 * math.pi * k / 200), 3)
        v = vd + (err if k % 2 else -err)
        over = (bad or {}).get(k, {})
        sig = {"A": {"Seq": seq, "V": v, "Vd": vd},
               "B": {"Seq": seq, "U": 100.0 * vd, "AlphaHat": k / n},
               "C": {"Seq": seq, "ZHat": 1e-3 * vd, "Eo": 0.0}}
        for x in sig:
            sig[x].update({key: val for key, val in over.items() if key in sig[x]})
        strict = not over
        frames = {
            "A": (0x08, a.encode(sig["A"], strict=strict)),
            "B": (0x09, b.encode(sig["B"], strict=strict)),
            "C": (0x0A, c.encode(sig["C"], strict=strict)),
        }
        for i, (x, (cmd, data)) in enumerate(frames.items()):
            if k in drop and x in drop_messages:
                continue
            writer.on_message_received(can.Message(
                timestamp=t + 1e-4 * i, arbitration_id=base | cmd, is_extended_id=False,
                data=data, channel="can0"))
        if heartbeats and k % 10 == 0:
            state, fault = state_at(k)
            writer.on_message_received(can.Message(
                timestamp=t + 5e-4, arbitration_id=base | 0x02, is_extended_id=False,
                data=hb_data(db, state, fault, k // 10), channel="can0"))
    for m in extra:
        writer.on_message_received(m)
    writer.stop()
    return path


#: Every sample counts, whatever the drive's state (the report's default
#: counts OperationEnabled stretches only, see the state tests below).
ANY_STATE = Window(states=None)


def report(path, db, **kw):
    return epac_log.report_log(path, db, warn=Warnings(stream=None), progress=False, **kw)


# --------------------------------------------------------------------------
# report figures

def test_report_tracking_alpha_force_states_faults(tmp_path, db):
    log = make_log(tmp_path / "run.log", db)
    r = report(log, db, window=ANY_STATE)
    assert r["node"] == 1 and r["nodes_seen"] == [1]
    tr = r["tracking"]
    assert tr["samples"] == 600
    assert tr["rms_error_m_per_s"] == pytest.approx(TRACK_ERR, abs=ERR_TOL)
    assert tr["max_error_m_per_s"] == pytest.approx(TRACK_ERR, abs=ERR_TOL)
    assert r["alpha_hat"]["min"] == 0.0
    assert r["alpha_hat"]["final"] == pytest.approx(599 / 600, abs=1e-6)
    assert r["force"]["max"] == pytest.approx(1000.0, abs=1e-3)
    assert r["force"]["min"] == pytest.approx(-1000.0, abs=1e-3)
    assert r["telemetry"]["seq_gaps"] == 0 and r["telemetry"]["frames_lost"] == 0
    assert [(s["state"], s["name"]) for s in r["states"]] == [
        (0, "SwitchOnDisabled"), (1, "OperationEnabled"), (3, "Fault")]
    assert [s["t_s"] for s in r["states"]] == pytest.approx([5e-4, 1.0005, 4.0005], abs=TIME_TOL)
    assert len(r["faults"]) == 1
    assert r["faults"][0]["name"] == "Watchdog" and r["faults"][0]["code"] == 1
    assert r["faults"][0]["t_s"] == pytest.approx(4.0005, abs=TIME_TOL)
    hb = r["heartbeat"]
    assert hb["count"] == 60 and hb["late"] == 0
    assert hb["max_gap_s"] == pytest.approx(0.1, abs=TIME_TOL)
    rates = {m["name"]: m for m in r["messages"]}
    assert rates["TelemetryA"]["rate_hz"] == pytest.approx(100.0, rel=1e-4)
    assert rates["TelemetryA"]["count"] == 600
    assert rates["TelemetryA"]["interval_std_s"] < 1e-5
    assert rates["Heartbeat"]["rate_hz"] == pytest.approx(10.0, rel=1e-4)


def test_nonfinite_telemetry_is_counted_warned_and_left_out(tmp_path, db, capsys):
    # one NaN or inf sample used to turn the RMS or the force
    # range into null without a word.
    nan, inf = float("nan"), float("inf")
    bad = {250: {"V": nan}, 260: {"V": inf}, 300: {"U": inf}, 310: {"U": -inf},
           320: {"ZHat": nan}}
    log = make_log(tmp_path / "nan.log", db, bad=bad)
    warn = Warnings(stream=None)
    r = epac_log.report_log(log, db, window=ANY_STATE, warn=warn, progress=False)
    tr = r["tracking"]
    assert tr["samples"] == 598
    assert tr["rms_error_m_per_s"] == pytest.approx(TRACK_ERR, abs=ERR_TOL)
    assert tr["max_error_m_per_s"] == pytest.approx(TRACK_ERR, abs=ERR_TOL)
    assert r["force"]["max"] == pytest.approx(1000.0, abs=1e-3)
    assert r["force"]["min"] == pytest.approx(-1000.0, abs=1e-3)
    assert r["force"]["max_abs_n"] == pytest.approx(1000.0, abs=1e-3)
    assert r["force"]["samples"] == 598
    assert r["observer"]["zhat_max_m"] == pytest.approx(1e-2, abs=1e-6)
    assert r["nonfinite"] == {"TelemetryA.V": 2, "TelemetryB.U": 2, "TelemetryC.ZHat": 1}
    # each one is a warning naming the file, the line and the signal
    assert warn.count == 5
    assert any(w.startswith(f"{log}:") and "TelemetryA V = nan" in w for w in warn.first)
    assert any("TelemetryB U = -inf" in w for w in warn.first)
    # the CLI says so too, and its JSON stays valid
    assert epac_log.main(["report", str(log), "--json", str(tmp_path / "r.json")]) == 0
    cap = capsys.readouterr()
    assert "non-finite samples left out of the metrics: TelemetryA.V 2" in cap.out
    assert "TelemetryC ZHat = nan" in cap.err
    assert json.loads((tmp_path / "r.json").read_text())["nonfinite"]["TelemetryB.U"] == 2


def test_nonfinite_trace_rows_are_left_out(tmp_path):
    from epac_tools.logstats import TRACE_HEADER, read_trace, trace_figures
    path = tmp_path / "trace.csv"
    rows = [TRACE_HEADER]
    for k in range(100):
        v = "nan" if k == 40 else f"{0.5 + (0.01 if k % 2 else -0.01)}"
        u = "inf" if k == 41 else f"{k}"
        rows.append(f"{k * 1e-3},0.5,0,{v},{u},0.001,0.001,0.5,0.1,0.2,{k * 5e-4}")
    path.write_text("\n".join(rows) + "\n")
    f = trace_figures(read_trace(path))
    assert f["tracking"]["samples"] == 99
    assert f["tracking"]["rms_error_m_per_s"] == pytest.approx(0.01, abs=1e-12)
    assert f["force"]["max"] == 99.0 and f["force"]["max_abs_n"] == 99.0
    assert f["observer"]["z_rms_error_m"] == 0.0
    assert f["nonfinite"] == {"trace.v": 1, "trace.u": 1}


def test_trace_columns_are_read_by_name(tmp_path):
    from epac_tools.errors import BadInput
    from epac_tools.logstats import TRACE_HEADER, TRACE_REQUIRED, read_trace
    assert TRACE_HEADER.split(",")[-1] == "x_m"
    assert TRACE_HEADER.split(",")[:len(TRACE_REQUIRED)] == list(TRACE_REQUIRED)
    # the header's order, whatever it is: here reversed, with one column more
    names = list(reversed(TRACE_HEADER.split(","))) + ["extra"]
    path = tmp_path / "trace.csv"
    path.write_text(",".join(names) + "\n" +
                    ",".join(str(i) for i in range(len(names))) + "\n")
    cols = read_trace(path)
    assert set(cols) == set(names)
    assert all(cols[n][0] == i for i, n in enumerate(names))
    # a trace without x_m (an older epac-sil's) is still read
    old = tmp_path / "old.csv"
    old.write_text(",".join(TRACE_REQUIRED) + "\n" + ",".join(["1"] * 10) + "\n")
    assert set(read_trace(old)) == set(TRACE_REQUIRED)
    # rows that do not match the header are an error naming the file
    bad = tmp_path / "short.csv"
    bad.write_text(TRACE_HEADER + "\n" + ",".join(["1"] * 10) + "\n")
    with pytest.raises(BadInput, match="short.csv: 10 columns in the rows, 11 in the header"):
        read_trace(bad)


def test_report_window_and_cli_json(tmp_path, db, capsys):
    log = make_log(tmp_path / "run.log", db, n=300)
    out = tmp_path / "r.json"
    assert epac_log.main(["report", str(log), "--json", str(out), "--t-start", "1",
                          "--state", "any", "-q"]) == 0
    text = capsys.readouterr().out
    assert "RMS |e|" in text and "bus: load" in text
    r = json.loads(out.read_text())
    for key in ("rms_error_m_per_s", "max_error_m_per_s", "samples"):
        assert key in r["tracking"]
    for key in ("seq_gaps", "frames_lost"):
        assert key in r["telemetry"]
    assert {"min", "max", "final"} <= set(r["alpha_hat"])
    assert {"min", "max"} <= set(r["force"])
    assert "load_percent" in r["bus"] and "max_gap_s" in r["heartbeat"]
    assert isinstance(r["states"], list) and isinstance(r["faults"], list)
    # samples at t = 0, 0.01, ... 2.99 s after the origin; t >= 1 s leaves 200
    assert r["tracking"]["samples"] == 200


def test_negative_times_with_exponents(tmp_path, db):
    # '--t-start -1e-3' was refused by argparse ('expected one argument')
    log = make_log(tmp_path / "run.log", db, n=100)
    out = tmp_path / "r.json"
    assert epac_log.main(["report", str(log), "--t-start", "-1e-3", "--json", str(out),
                          "--state", "any", "-q"]) == 0
    r = json.loads(out.read_text())
    assert r["tracking"]["samples"] == 100 and r["tracking"]["t_start_s"] == -1e-3


def test_heartbeat_gap_found(tmp_path, db):
    # a heartbeat missing at sample 200: one interval of 0.2 s > 1.5 x 0.1 s
    path = tmp_path / "hb.log"
    make_log(path, db, n=400)
    lines = [ln for ln in path.read_text().splitlines()
             if not (ln.startswith(f"({T0 + 2.0005:f})") and " 022#" in ln)]
    path.write_text("\n".join(lines) + "\n")
    hb = report(path, db)["heartbeat"]
    assert hb["late"] == 1
    assert hb["max_gap_s"] == pytest.approx(0.2, abs=TIME_TOL)
    assert hb["counter_lost"] == 1
    assert hb["late_positions"][0]["t_s"] == pytest.approx(2.1005, abs=TIME_TOL)


# --------------------------------------------------------------------------
# Seq gaps

def test_seq_gaps_exact_count_and_position(tmp_path, db):
    # single sample 50, five samples 120..124 (only TelemetryA), and 300
    # consecutive samples 700..999: more than one Seq wrap. Loss is what the
    # counters say: 300 = 256 + 44, so 44 lost, and the step,
    # 3.01 s for 45 counter steps, is reported as one the counters cannot
    # tell (no heartbeats in this log to tell it either), with the 300 the
    # timestamps suggest.
    drop_all = {50} | set(range(700, 1000))
    log = tmp_path / "gaps.log"
    a_only = set(range(120, 125))
    make_log(log, db, n=1200, drop=drop_all, heartbeats=False)
    text = [ln for ln in log.read_text().splitlines()
            if not (" 028#" in ln and any(ln.startswith(f"({T0 + k * PERIOD:f})")
                                          for k in a_only))]
    log.write_text("\n".join(text) + "\n")
    r = report(log, db)
    tm = r["telemetry"]
    per = tm["per_message"]
    assert per["TelemetryA"]["seq_gaps"] == 3 and per["TelemetryA"]["frames_lost"] == 1 + 5 + 44
    assert per["TelemetryB"]["seq_gaps"] == 2 and per["TelemetryB"]["frames_lost"] == 1 + 44
    assert per["TelemetryC"]["frames_lost"] == 45
    assert tm["seq_gaps"] == 7 and tm["frames_lost"] == 50 + 45 + 45
    a_gaps = [(g["after_seq"], g["seq"], g["lost"], round(g["t_s"], 4))
              for g in tm["gaps"] if g["message"] == "TelemetryA"]
    assert a_gaps == [(49, 51, 1, 0.51), (119, 125, 5, 1.25),
                      (699 % 256, 1000 % 256, 44, 10.0)]
    assert tm["duplicates"] == 0
    un = tm["unresolved"]
    assert un["count"] == 3 and un["resolved_by_heartbeat"] == 0
    assert [(p["message"], p["lost"], p["lost_if_the_time_is_right"], round(p["t_s"], 4))
            for p in un["positions"]] == [(m, 44, 300, round(10.0 + 1e-4 * i, 4))
                                          for i, m in enumerate(("TelemetryA", "TelemetryB",
                                                                 "TelemetryC"))]


def test_samples_between_wrap():
    assert samples_between(1, 0.01, 0.01) == 1
    assert samples_between(2, 0.02, 0.01) == 2
    assert samples_between(45, 3.01, 0.01) == 301          # 45 + 256
    assert samples_between(0, 2.56, 0.01) == 256           # a whole wrap
    assert samples_between(-1 % 256, 2.55, 0.01) == 255


# --------------------------------------------------------------------------
# corrupt lines, unknown ids, standard vs extended

def test_corrupt_and_truncated_lines_warn_with_file_and_line(tmp_path, db):
    log = make_log(tmp_path / "bad.log", db, n=100, heartbeats=False)
    lines = log.read_text().splitlines()
    assert len(lines) == 300
    lines.insert(10, "this is not a candump line")            # line 11
    lines.insert(20, "(1700000000.5) can0 028#01020")          # line 21, odd hex
    lines.insert(30, "(1700000000.6) can0 02")                 # line 31, truncated
    lines.insert(40, "(17000x0000.7) can0 028#0102030405060708")  # line 41
    lines.append("(1700000009.9) can0 028#0011")               # valid, unknown? no: short
    log.write_text("\n".join(lines) + "\n(1700000009.99) can0 02A#00")  # truncated end
    warn = Warnings(stream=None)
    frames = list(read_frames(log, warn=warn, progress=False))
    assert warn.count == 4
    where = [w.split(": ", 1)[0] for w in warn.first]
    assert where == [f"{log}:11", f"{log}:21", f"{log}:31", f"{log}:41"]
    assert len(frames) == 300 + 2
    assert frames[-1][1] == "306"                               # its line number
    s = epac_log.decode_log(log, db, out_dir=tmp_path / "csv", warn=Warnings(stream=None),
                            progress=False)
    assert s["decoded"]["TelemetryA"] == 100
    assert s["decoded"]["TelemetryB"] == 100
    # the two short frames are counted as decode errors, not dropped silently
    assert {d["id"]: d["count"] for d in s["decode_errors"]} == {"0x028": 1, "0x02A": 1}


def test_cli_warning_names_file_and_line(tmp_path, db, capsys):
    log = make_log(tmp_path / "bad.log", db, n=10, heartbeats=False)
    lines = log.read_text().splitlines()
    lines.insert(4, "(1700000000.5) can0 028#zz")
    log.write_text("\n".join(lines) + "\n")
    assert epac_log.main(["decode", str(log), "--long", str(tmp_path / "l.csv"), "-q"]) == 0
    err = capsys.readouterr().err
    assert f"{log}:5:" in err


def test_corrupt_asc_line_and_truncated_gzip(tmp_path, db):
    log = make_log(tmp_path / "a.log", db, n=50, heartbeats=False)
    asc = tmp_path / "a.asc"
    convert(log, asc)
    lines = asc.read_text().splitlines()
    k = next(i for i, ln in enumerate(lines) if " Rx " in ln) + 3
    lines[k] = lines[k][:lines[k].index(" d 8 ") + 12]          # data cut short
    lines.insert(k + 5, "   1.2")                               # a bare timestamp
    asc.write_text("\n".join(lines) + "\n")
    warn = Warnings(stream=None)
    frames = list(read_frames(asc, warn=warn, progress=False))
    assert warn.count == 2
    assert warn.first[0].startswith(f"{asc}:{k + 1}:")
    assert warn.first[1].startswith(f"{asc}:{k + 6}:")
    assert len(frames) == 150 - 1

    gz = tmp_path / "a.log.gz"
    with gzip.open(gz, "wt") as f:
        f.write(log.read_text())
    assert len(list(read_frames(gz, warn=Warnings(stream=None), progress=False))) == 150
    data = gz.read_bytes()
    cut = tmp_path / "cut.log.gz"
    cut.write_bytes(data[: len(data) // 2])
    warn = Warnings(stream=None)
    frames = list(read_frames(cut, warn=warn, progress=False))
    assert 0 < len(frames) < 150 and warn.count >= 1
    assert "ends early" in " ".join(warn.first)


def test_unknown_ids_counted_and_ext_kept_apart(tmp_path, db):
    extra = [
        can.Message(timestamp=T0 + 0.001, arbitration_id=0x22, is_extended_id=True,
                    data=hb_data(db, 1, 0, 0)),                 # extended: not a Heartbeat
        can.Message(timestamp=T0 + 0.002, arbitration_id=0x22, is_extended_id=True,
                    data=b"\x00"),
        can.Message(timestamp=T0 + 0.003, arbitration_id=0x005, is_extended_id=False,
                    data=b"\x01"),  # node 0
        can.Message(timestamp=T0 + 0.004, arbitration_id=0x03F, is_extended_id=False,
                    data=b""),     # cmd 31
        can.Message(timestamp=T0 + 0.005, is_error_frame=True),
    ]
    log = make_log(tmp_path / "ids.log", db, n=20, extra=extra)
    s = epac_log.decode_log(log, db, long_csv=tmp_path / "long.csv",
                            warn=Warnings(stream=None), progress=False)
    assert s["decoded"]["Heartbeat"] == 2
    assert {(u["id"], u["ext"]): u["count"] for u in s["unknown_ids"]} == {
        ("0x005", False): 1, ("0x03F", False): 1, ("0x00000022", True): 2}
    assert s["error_frames"] == 1
    rows = (tmp_path / "long.csv").read_text().splitlines()
    assert rows[0] == "t,channel,id,ext,node,message,signal,value"
    assert not any(",0x00000022," in r for r in rows)
    assert any(",0x022,0,1,Heartbeat,State," in r for r in rows)
    r = report(log, db)
    assert r["heartbeat"]["count"] == 2
    assert r["bus"]["error_frames"] == 1
    assert {(u["id"], u["ext"]) for u in r["unknown_ids"]} == {
        ("0x005", False), ("0x03F", False), ("0x00000022", True)}


def test_node_mapping(tmp_path, db):
    log = make_log(tmp_path / "n3.log", db, n=50, node=3)
    dec = Decoder(db)
    m, node = dec.lookup(3 << 5 | 8, False)
    assert (m.name, node) == ("TelemetryA", 3)
    assert dec.lookup(0x7E0, False)[0].name == "CommandBroadcast"
    r = report(log, db, window=ANY_STATE)
    assert r["node"] == 3 and r["tracking"]["samples"] == 50
    assert report(log, db, node=1, window=ANY_STATE)["tracking"]["samples"] == 0


# --------------------------------------------------------------------------
# format round trip

def _frames(path):
    return [m for m, _ in read_frames(path, warn=Warnings(stream=None), progress=False)]


@pytest.mark.parametrize("t0", [T0 + 0.1234567, 0.0123456], ids=["epoch", "sim-time"])
def test_round_trip_log_blf_asc_log_loses_nothing(tmp_path, t0):
    msgs = []
    for k in range(200):
        t = t0 + k * 0.000731
        data = bytes((k * 7 + i) & 0xFF for i in range(k % 9))
        msgs.append(can.Message(timestamp=t, arbitration_id=(k * 37) & 0x7FF,
                                is_extended_id=False, data=data, is_rx=bool(k % 3)))
        if k % 5 == 0:
            msgs.append(can.Message(timestamp=t + 1e-4, arbitration_id=0x1ABCDE00 | k,
                                    is_extended_id=True, data=data[:4]))
        if k % 50 == 0:
            msgs.append(can.Message(timestamp=t + 2e-4, arbitration_id=0x123,
                                    is_extended_id=False, is_remote_frame=True, dlc=k % 9))
            msgs.append(can.Message(timestamp=t + 3e-4, arbitration_id=0x22,
                                    is_extended_id=True, data=b""))
    src = tmp_path / "a.log"
    w = CanutilsLogWriter(str(src), channel="can0")
    for m in msgs:
        w.on_message_received(m)
    w.stop()
    blf, asc, back = tmp_path / "b.blf", tmp_path / "c.asc", tmp_path / "d.log"
    assert epac_log.main(["convert", str(src), str(blf), "-q"]) == 0
    assert epac_log.main(["convert", str(blf), str(asc), "-q"]) == 0
    assert epac_log.main(["convert", str(asc), str(back), "-q"]) == 0
    orig, final = _frames(src), _frames(back)
    assert len(orig) == len(final) == len(msgs)
    for a, b in zip(orig, final):
        assert (a.arbitration_id, a.is_extended_id, a.is_remote_frame, a.dlc,
                bytes(a.data), a.is_rx) == \
               (b.arbitration_id, b.is_extended_id, b.is_remote_frame, b.dlc,
                bytes(b.data), b.is_rx)
        assert b.timestamp == pytest.approx(a.timestamp, abs=TIME_TOL)
    for mid in (blf, asc):
        assert len(_frames(mid)) == len(msgs)


def test_convert_error_frames_survive(tmp_path):
    src = tmp_path / "e.log"
    w = CanutilsLogWriter(str(src))
    w.on_message_received(can.Message(timestamp=T0, arbitration_id=0x28,
                                      is_extended_id=False, data=b"\x01"))
    w.on_message_received(can.Message(timestamp=T0 + 0.5, is_error_frame=True))
    w.stop()
    for suffix in (".blf", ".asc"):
        out = tmp_path / f"e{suffix}"
        convert(src, out)
        frames = _frames(out)
        assert [m.is_error_frame for m in frames] == [False, True]


# --------------------------------------------------------------------------
# bus load

# The frame's bits, one frame at a time, as a transmitter puts them on the
# wire: the oracle for logstats.frame_bits_array (the one place the reports
# compute them, for numpy batches), written from the CAN 2.0 frame format
# alone (a bit string, the CRC register bit by bit, the stuffed stream).

def _oracle_crc15(bits: str) -> int:
    """CRC-15/CAN: each bit shifted through the register (poly 0x4599)."""
    crc = 0
    for b in bits:
        top = ((crc >> 14) & 1) ^ int(b)
        crc = (crc << 1) & 0x7FFF
        if top:
            crc ^= 0x4599
    return crc


def _oracle_stuffable(arb, ext, rtr, dlc, data) -> str:
    """SOF to the end of the CRC, before stuffing (dominant = '0')."""
    r = "1" if rtr else "0"
    if ext:
        head = f"0{(arb >> 18) & 0x7FF:011b}11{arb & 0x3FFFF:018b}{r}00{dlc & 0xF:04b}"
    else:
        head = f"0{arb & 0x7FF:011b}{r}00{dlc & 0xF:04b}"
    body = "" if rtr else "".join(f"{b:08b}" for b in data[:min(dlc, 8)])
    bits = head + body
    return bits + f"{_oracle_crc15(bits):015b}"


def _stuff(bits):
    """Reference transmitter: the stuffed stream, built explicitly."""
    out, run, last = [], 0, None
    for b in bits:
        out.append(b)
        run = run + 1 if b == last else 1
        last = b
        if run == 5:
            s = "1" if b == "0" else "0"
            out.append(s)
            last, run = s, 1
    return "".join(out)


def _oracle_frame_bits(arb, ext, rtr, dlc, data, stuffing="count"):
    """(total bits incl. CRC delimiter, ACK, EOF and IFS, stuff bits)."""
    bits = _oracle_stuffable(arb, ext, rtr, dlc, data)
    stuff = {"count": len(_stuff(bits)) - len(bits), "worst": (len(bits) - 1) // 4,
             "none": 0}[stuffing]
    return len(bits) + 13 + stuff, stuff


def _frame_bits(arb, ext, rtr, dlc, data, stuffing="count"):
    """logstats.frame_bits_array of one frame, as ints."""
    row = np.zeros((1, 8), dtype=np.uint8)
    row[0, :len(data)] = list(data)
    bits, stuff = frame_bits_array([arb], [ext], [rtr], [dlc], row, stuffing)
    return int(bits[0]), int(stuff[0])


def _worst_data(arb, ext, dlc) -> bytes:
    """The data bytes that make the most stuff bits after this header: each
    data bit repeats the last level on the wire (a stuff bit included), so a
    stuff bit follows every four data bits."""
    head = _oracle_stuffable(arb, ext, False, dlc, b"")[:-15]     # SOF..DLC
    wire = _stuff(head)
    last, run = wire[-1], len(wire) - len(wire.rstrip(wire[-1]))
    out = []
    for _ in range(8 * min(dlc, 8)):
        out.append(last)
        run += 1
        if run == 5:
            last, run = ("1" if last == "0" else "0"), 1
    text = "".join(out)
    return bytes(int(text[i:i + 8], 2) for i in range(0, len(text), 8))


def test_crc15_check_value():
    bits = np.unpackbits(np.frombuffer(b"123456789", dtype=np.uint8))[None, :]
    assert crc15_rows(bits)[0] == 0x059E      # CRC-15/CAN catalogue check
    assert _oracle_crc15("".join(f"{b:08b}" for b in b"123456789")) == 0x059E


def test_frame_bits_hand_computed():
    # id 0, dlc 0: SOF..DLC is 19 dominant bits and their CRC is 0, so the
    # stuffable region is 34 zeros: a stuff bit after every 5 -> 6 stuff bits;
    # 34 + 13 (CRC delim, ACK, ACK delim, EOF 7, IFS 3) + 6 = 53 bits.
    assert _oracle_stuffable(0, False, False, 0, b"") == "0" * 34
    for frame_bits in (_frame_bits, _oracle_frame_bits):
        assert frame_bits(0, False, False, 0, b"", "count") == (53, 6)
        # unstuffed 47 + 8 n (11-bit), 67 + 8 n (29-bit); worst floor((L-1)/4)
        assert frame_bits(0x28, False, False, 8, bytes(8), "none") == (111, 0)
        assert frame_bits(0x28, False, False, 8, bytes(8), "worst") == (135, 24)
        assert frame_bits(0x28, True, False, 8, bytes(8), "none") == (131, 0)
        assert frame_bits(0x28, True, False, 0, b"", "worst") == (67 + 13, 13)
        assert frame_bits(0x123, False, True, 8, b"", "none") == (47, 0)  # remote: no data


@pytest.mark.parametrize("arb, ext, data", [
    (0x028, False, bytes.fromhex("011811813FF98501")),
    (0x7FF, False, b"\xff" * 8),
    (0x000, False, b"\x00" * 8),
    (0x1ABCDE00, True, bytes.fromhex("0f0f0f0f")),
])
def test_stuff_count_matches_reference_stream(arb, ext, data):
    bits = _oracle_stuffable(arb, ext, False, len(data), data)
    stuffed = _stuff(bits)
    assert "000000" not in stuffed and "111111" not in stuffed
    assert _frame_bits(arb, ext, False, len(data), data)[1] == len(stuffed) - len(bits)


def _random_frames(rng, n):
    """n frames: both id widths, remote ones, DLC 0..15, data uniform or
    made of long runs, and ids at their ends."""
    ext = rng.random(n) < 0.5
    arb = np.where(ext, rng.integers(0, 1 << 29, n), rng.integers(0, 1 << 11, n))
    arb[:4] = [0, 0x7FF, 0, (1 << 29) - 1]
    ext[:4] = [False, False, True, True]
    rtr = rng.random(n) < 0.15
    dlc = rng.integers(0, 16, n)
    runs = np.array([0x00, 0xFF, 0x0F, 0xF0, 0x87, 0x78, 0xC3, 0x3C, 0xE1, 0x1E], dtype=np.uint8)
    data = np.where((rng.random(n) < 0.5)[:, None],
                    rng.integers(0, 256, (n, 8)).astype(np.uint8),
                    rng.choice(runs, (n, 8)))
    return arb, ext, rtr, dlc, data


def test_frame_bits_array_matches_oracle_on_random_and_worst_frames():
    rng = np.random.default_rng(20240611)
    arb, ext, rtr, dlc, data = _random_frames(rng, 3000)
    # worst cases: the data that stuffs the most after each header
    worst = [(a, e, d) for e in (False, True) for a in ((0, 0x555, 0x7FF) if not e else
                                                        (0, 0x15555555, (1 << 29) - 1))
             for d in range(9)]
    warb = np.array([w[0] for w in worst])
    wdata = np.zeros((len(worst), 8), dtype=np.uint8)
    for i, (a, e, d) in enumerate(worst):
        wdata[i, :d] = list(_worst_data(a, e, d))
    arb = np.concatenate((arb, warb))
    ext = np.concatenate((ext, [w[1] for w in worst]))
    rtr = np.concatenate((rtr, np.zeros(len(worst), dtype=bool)))
    dlc = np.concatenate((dlc, [w[2] for w in worst]))
    data = np.concatenate((data, wdata))
    frames = [(int(arb[i]), bool(ext[i]), bool(rtr[i]), int(dlc[i]), bytes(data[i]))
              for i in range(len(arb))]
    for stuffing in STUFFING_MODES:
        bits, stuff = frame_bits_array(arb, ext, rtr, dlc, data, stuffing)
        want = [_oracle_frame_bits(*f, stuffing) for f in frames]
        assert [(int(b), int(s)) for b, s in zip(bits, stuff)] == want, stuffing
    counted = frame_bits_array(arb, ext, rtr, dlc, data)[1]
    bound = frame_bits_array(arb, ext, rtr, dlc, data, "worst")[1]
    assert np.all(counted <= bound)
    # the worst-case data stuff every fourth data bit: near the bound
    tail = counted[-len(worst):]
    assert all(s >= 2 * d for s, (_, _, d) in zip(tail, worst))


def test_bus_load_against_hand_computation(tmp_path, db):
    # 10 frames id 0x000 dlc 0 (53 bits each, see above) at 1 ms spacing and
    # one 29-bit frame dlc 8 (131 bits unstuffed) at 4.5 ms: span 9 ms.
    path = tmp_path / "bus.log"
    w = CanutilsLogWriter(str(path))
    for k in range(10):
        w.on_message_received(can.Message(timestamp=T0 + k * 1e-3, arbitration_id=0,
                                          is_extended_id=False, data=b""))
    ext = can.Message(timestamp=T0 + 4.5e-3, arbitration_id=0x1ABCDE00,
                      is_extended_id=True, data=bytes.fromhex("0102030405060708"))
    w.on_message_received(ext)
    w.stop()
    ext_bits, _ = _oracle_frame_bits(ext.arbitration_id, True, False, 8, bytes(ext.data))
    bus = report(path, db)["bus"]
    assert bus["bits"] == 10 * 53 + ext_bits
    # epoch timestamps in double: the 9 ms span is known to ~0.1 us
    assert bus["duration_s"] == pytest.approx(9e-3, abs=1e-6)
    assert bus["load_percent"] == pytest.approx(100 * (530 + ext_bits) / (1e6 * 9e-3),
                                                rel=1e-4)
    worst = report(path, db, stuffing="worst", bitrate=500e3)["bus"]
    # worst case: 11-bit dlc 0: 34 stuffable -> 8 stuff -> 55 bits;
    # 29-bit dlc 8: 118 stuffable -> 29 stuff -> 160 bits
    assert worst["bits"] == 10 * 55 + 160
    assert worst["load_percent"] == pytest.approx(100 * 710 / (500e3 * 9e-3), rel=1e-4)


# --------------------------------------------------------------------------
# streaming

def _write_big_log(path, n_samples):
    """n_samples x 3 telemetry frames, written as text (fast)."""
    with open(path, "w") as f:
        for k in range(n_samples):
            t = T0 + k * PERIOD
            seq = k % 256
            for i, cmd in enumerate(("028", "029", "02A")):
                f.write(f"({t + 1e-4 * i:.6f}) can0 {cmd}#{seq:02X}0000803F00E803 R\n")


def test_memory_flat_on_large_log(tmp_path, db, monkeypatch):
    # report reads numpy batches of logio.BATCH_FRAMES frames (16384: a few
    # MiB of arrays); with batches of 500 both logs span several batches, so
    # the same bounds as for the frame-at-a-time reader show that memory
    # does not grow with the log.
    monkeypatch.setattr(logio, "BATCH_FRAMES", 500)
    small, large = tmp_path / "small.log", tmp_path / "large.log"
    _write_big_log(small, 500)       # 1 500 frames
    _write_big_log(large, 5000)      # 15 000 frames (tracemalloc slows Python ~5x)

    def peak(path):
        tracemalloc.start()
        try:
            epac_log.decode_log(path, db, out_dir=tmp_path / path.stem,
                                warn=Warnings(stream=None), progress=False)
            report(path, db)
            return tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()

    peak(small)                     # warm caches (cantools, regex, imports)
    p_small, p_large = peak(small), peak(large)
    print(f"tracemalloc peak: {p_small} B (1 500 frames), {p_large} B (15 000 frames)")
    assert p_large < 1024 * 1024, p_large
    assert p_large < 1.1 * p_small + 32 * 1024, (p_small, p_large)


# --------------------------------------------------------------------------
# plots

def _check_pngs(paths, position=False):
    """The figures; position.png when the run has an axis position
    (TelemetryD Position, or a trace's x_m)."""
    assert {p.name for p in paths} == {"velocity.png", "tracking_error.png", "alpha.png",
                                       "force.png", "z.png"} | (
        {"position.png"} if position else set())
    for p in paths:
        data = p.read_bytes()
        assert data[:8] == PNG_SIGNATURE and len(data) > 5000, p


def test_plot_log(tmp_path, db, capsys):
    log = make_log(tmp_path / "run.log", db, n=300)
    assert epac_log.main(["plot", str(log), "-o", str(tmp_path / "fig"), "-q"]) == 0
    _check_pngs([Path(x) for x in capsys.readouterr().out.split()])


def test_plot_window_states_and_settled_error(tmp_path, db, capsys):
    from epac_tools.logplot import _state_spans, series_from_log, settled_mask
    log = make_log(tmp_path / "run.log", db, n=600)
    s = series_from_log(log, db, warn=Warnings(stream=None), progress=False)
    # the states shade the figures: disabled, enabled from 1.0005 s, fault from 4.0005 s
    assert [st for _, st in s["states"]] == [0, 1, 3]
    assert [t for t, _ in s["states"]] == pytest.approx([5e-4, 1.0005, 4.0005], abs=TIME_TOL)
    assert _state_spans(s["states"], s["t_last"], 2.0, 5.0) == [
        (2.0, pytest.approx(4.0005, abs=TIME_TOL), 1), (pytest.approx(4.0005, abs=TIME_TOL),
                                                          5.0, 3)]
    assert epac_log.main(["plot", str(log), "-o", str(tmp_path / "w"), "--t-start", "1",
                          "--t-end", "3", "-q"]) == 0
    _check_pngs([Path(x) for x in capsys.readouterr().out.split()])
    assert epac_log.main(["plot", str(log), "-o", str(tmp_path / "w"), "--t-start", "3",
                          "--t-end", "2", "-q"]) == 2
    assert "--t-end (2 s) must be after --t-start (3 s)" in capsys.readouterr().err
    assert epac_log.main(["plot", str(log), "-o", str(tmp_path / "w"), "--t-start", "50",
                          "-q"]) == 2
    assert "no telemetry between 50 s and inf s" in capsys.readouterr().err
    # the settled error: 0.2 s after the start, an Enable and each step left out
    t = np.arange(0, 4, 0.01)
    vd = np.where((t // 1) % 2 == 0, 10.0, -10.0)
    m = settled_mask(t, vd, 0.2, 2.0, starts=[2.5])
    left_out = t[~m]
    for edge in (0.0, 1.0, 2.0, 2.5, 3.0):
        near = (t >= edge - 1e-9) & (t < edge + 0.2 - 1e-9)
        assert np.all(~m[near]), edge
    assert len(left_out) == 5 * 20
    assert np.all(settled_mask(t, vd, 0.0, 2.0))


@pytest.fixture(scope="module")
def sil_run(tmp_path_factory):
    if not SIL.exists():
        pytest.skip(f"{SIL} not built (make build/bin/epac-sil)")
    out = tmp_path_factory.mktemp("sil")
    subprocess.run([str(SIL), "--paper", "--duration", "2", "--out", str(out)], check=True,
                   capture_output=True)
    return out


def test_plot_sil_trace(tmp_path, sil_run, capsys):
    assert epac_log.main(["plot", str(sil_run / "trace.csv"), "-o", str(tmp_path / "f")]) == 0
    _check_pngs([Path(x) for x in capsys.readouterr().out.split()], position=True)


# --------------------------------------------------------------------------
# compare

def test_compare_two_logs_difference_and_ratio(tmp_path, db, capsys):
    a = make_log(tmp_path / "a.log", db, n=200, err=0.01)
    b = make_log(tmp_path / "b.log", db, n=200, err=0.02)
    out = tmp_path / "cmp.json"
    assert epac_log.main(["compare", str(a), str(b), "--json", str(out), "-q"]) == 0
    assert "tracking.rms_error_m_per_s" in capsys.readouterr().out
    rows = {r["key"]: r for r in json.loads(out.read_text())["rows"]}
    row = rows["tracking.rms_error_m_per_s"]
    assert row["ratio"] == pytest.approx(2.0, rel=1e-3)
    assert row["diff"] == pytest.approx(0.01, abs=1e-5)
    assert rows["tracking.samples"]["ratio"] == 1.0


def test_compare_sil_dir_with_its_trace(tmp_path, sil_run, capsys):
    out = tmp_path / "cmp.json"
    summary = json.loads((sil_run / "summary.json").read_text())
    assert epac_log.main(["compare", str(sil_run), str(sil_run / "trace.csv"),
                          "--t-start", str(summary["metrics"]["t_start_s"]),
                          "--json", str(out)]) == 0
    rows = {r["key"]: r for r in json.loads(out.read_text())["rows"]}
    m = summary["metrics"]
    assert rows["tracking.rms_error_m_per_s"]["a"] == m["rms_err_m_per_s"]
    # trace.csv is written with fewer digits than the summary's metrics
    assert rows["tracking.rms_error_m_per_s"]["ratio"] == pytest.approx(1.0, rel=1e-4)
    assert rows["tracking.samples"]["b"] == m["window_samples"]
    assert rows["alpha_hat.final"]["ratio"] == pytest.approx(1.0, rel=1e-6)


# --------------------------------------------------------------------------
# CLI errors and help

@pytest.mark.parametrize("argv, needle", [
    (["report", "missing.log"], "missing.log: no such file"),
    (["decode", "x.txt", "-o", "d"], "unknown log format"),
    (["convert", "missing.blf", "out.asc"], "missing.blf: no such file"),
    (["plot", "nope.csv", "-o", "d"], "nope.csv: no such file"),
    (["report", "x.log", "--dbc", "no.dbc"], "no.dbc: DBC file not found"),
])
def test_errors_exit_2_with_clear_message(tmp_path, monkeypatch, capsys, argv, needle):
    monkeypatch.chdir(tmp_path)
    assert epac_log.main(argv) == 2
    assert needle in capsys.readouterr().err


def test_bad_trace_header(tmp_path, capsys):
    bad = tmp_path / "trace.csv"
    bad.write_text("t,v\n0,1\n")
    assert epac_log.main(["plot", str(bad), "-o", str(tmp_path / "f")]) == 2
    assert f"{bad}:1: not a SIL trace" in capsys.readouterr().err


@pytest.mark.parametrize("cmd, words", [
    (None, ["m/s", "candump", ".blf", "exit status"]),
    ("decode", ["t,channel,id,ext,node,message,signal,value", "m/s"]),
    ("report", ["rms_error_m_per_s", "bit/s", "stuff", "modulo 256"]),
    ("plot", ["velocity.png", "in s", "m/s", "trace.csv"]),
    ("compare", ["summary.json", "B / A"]),
    ("convert", [".asc", ".blf", "timestamps"]),
])
def test_help_explains_units_and_formats(capsys, cmd, words):
    # run_main returns argparse's status for --help instead of exiting
    assert epac_log.main(([cmd] if cmd else []) + ["--help"]) == 0
    out = capsys.readouterr().out
    for w in words:
        assert w in out, w


def test_load_dbc_default():
    assert load_dbc().get_message_by_name("TelemetryA").frame_id == 0x28
