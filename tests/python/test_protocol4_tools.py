"""The tools know protocol 4: mode 4 (pi) and the new parameters (30 ki, 36
a_max ... 44 enable_active_high) with their units, TelemetryD in the
master's run summary and monitor.  The names and units are checked against
the firmware's own table (firmware/src/epac_param_table.c), so a parameter
added there and not here fails."""
import re
from pathlib import Path

import pytest

from epac_tools import commands, master
from epac_tools.errors import BadInput
from epac_tools.model import SPEC_BY_NAME
from epac_tools.protocol import MODE_CODES, MODE_NAMES, Decoded, Protocol
from epac_tools.runstats import RunStats, format_summary, run_summary

ROOT = Path(__file__).resolve().parents[2]
TABLE = (ROOT / "firmware" / "src" / "epac_param_table.c").read_text()
PROTO = Protocol()


def firmware_params():
    """name -> unit of every entry of the firmware's parameter tables."""
    return {m.group(1): m.group(2) for m in
            re.finditer(r'EPAC_PARAM_\w+,\s*"(\w+)",\s*"([^"]*)"', TABLE)}


def test_every_dbc_parameter_has_the_firmwares_unit():
    fw = firmware_params()
    assert set(PROTO.param_ids) == set(fw), "the DBC's ParamId table and the firmware's"
    for name in ("ki", "a_max", "stop_cat", "pos_min", "pos_max", "enc_res", "enc_dir",
                 "amp_n_per_v", "amp_offset_v", "enable_active_high"):
        assert name in PROTO.param_ids
    for name, unit in fw.items():
        if name in SPEC_BY_NAME:
            continue                      # the model's units (model.py)
        want = "" if unit == "-" else unit
        assert commands.param_unit(name) == want, name


def test_mode_names_are_the_firmwares():
    text = re.search(r'"mode",\s*"-",\s*"([^"]+)"', TABLE).group(1)
    fw = {int(code): name for code, name in re.findall(r"(\d+) (\w+)", text)}
    assert fw == MODE_NAMES
    assert MODE_NAMES[4] == "pi" and MODE_CODES["pi"] == 4


def test_param_values_take_mode_names():
    assert commands.param_value("mode", "pi") == 4.0
    assert commands.param_value("mode", "robust") == 3.0
    assert commands.param_value("mode", "4") == 4.0
    assert commands.param_value("ki", "9794") == 9794.0
    with pytest.raises(BadInput, match="a value of parameter mode, not of k"):
        commands.param_value("k", "pi")
    with pytest.raises(BadInput, match="mode takes adaptive, viscous, none, robust, pi"):
        commands.param_value("mode", "fast")
    assert master.param_value_text("pi") == "pi"
    assert master.param_value_text("2.5") == 2.5


def test_param_file_and_response_know_mode_pi(tmp_path):
    f = tmp_path / "p.txt"
    f.write_text("param-write mode pi\nparam-write ki 9794\nparam-write a_max 20\n")
    assert commands.parse_param_file(str(f), PROTO) == [("mode", 4.0, 1), ("ki", 9794.0, 2),
                                                        ("a_max", 20.0, 3)]
    f.write_text("param-write ki pi\n")
    with pytest.raises(BadInput, match=r"p.txt:1: 'pi' is a value of parameter mode"):
        commands.parse_param_file(str(f), PROTO)
    resp = Decoded("ParamResponse", 1, {"ParamId": PROTO.param_ids["mode"], "Status": 0,
                                        "Op": 1, "Value": 4.0}, 0.0)
    assert commands.format_param_response(PROTO, resp).endswith("value 4 (pi)")
    resp = Decoded("ParamResponse", 1, {"ParamId": PROTO.param_ids["a_max"], "Status": 0,
                                        "Op": 0, "Value": 20.0}, 0.0)
    assert commands.format_param_response(PROTO, resp).endswith("value 20 m/s^2")


def _sample(stats, t, seq, e, state=None):
    stats(Decoded("TelemetryA", 1, {"Seq": seq, "V": 1.0 + e, "Vd": 1.0}, t))
    stats(Decoded("TelemetryB", 1, {"Seq": seq, "U": 0.0, "AlphaHat": 0.5}, t))
    stats(Decoded("TelemetryC", 1, {"Seq": seq, "ZHat": 0.0, "Eo": 0.0}, t))
    if state is not None:
        stats(Decoded("TelemetryD", 1, {
            "Seq": seq, "State": state, "FaultCode": 0, "FlagSaturated": 0,
            "FlagModelBad": 0, "FlagTravelBrake": 0, "FlagSetpointLimited": 0,
            "FlagPositionValid": 1, "Position": 0.1 * seq}, t))


def test_run_summary_counts_a_sample_by_its_telemetryd_state():
    # the sender's window is still open, but the drive is Stopping (a ramp)
    # for the last 5 samples: their errors are not tracking
    stats = RunStats(1, 0.1)
    stats.window = True
    for k in range(20):
        _sample(stats, 0.01 * k, k, 0.01 if k < 15 else 0.5, state=1 if k < 15 else 4)
    stats.finish()
    doc = run_summary(_link(), stats, commands.Pacing(), _info())
    assert doc["tracking"]["samples"] == 15
    assert doc["tracking"]["rms_m_per_s"] == pytest.approx(0.01, abs=1e-9)
    assert doc["tracking"]["left_out_not_enabled"] == 5
    assert doc["telemetry_complete_samples"] == 20
    assert doc["seq_gaps"]["TelemetryD"]["gaps"] == 0
    text = format_summary(doc)
    assert "20 with A, B, C and D" in text
    assert "5 samples whose TelemetryD State was not OperationEnabled left out" in text
    # a drive without TelemetryD (protocol 3): as before, A, B and C
    old = RunStats(1, 0.1)
    old.window = True
    for k in range(10):
        _sample(old, 0.01 * k, k, 0.02)
    old.finish()
    doc = run_summary(_link(), old, commands.Pacing(), _info())
    assert doc["tracking"]["samples"] == 10 and "TelemetryD" not in doc["seq_gaps"]
    assert doc["telemetry_complete_samples"] == 10
    assert "10 with A, B and C" in format_summary(doc)


def test_monitor_prints_telemetryd():
    d = Decoded("TelemetryD", 2, {"Seq": 7, "State": 4, "FaultCode": 7, "FlagSaturated": 0,
                                  "FlagModelBad": 0, "FlagTravelBrake": 1,
                                  "FlagSetpointLimited": 1, "FlagPositionValid": 1,
                                  "Position": 0.125}, 1.5)
    assert commands.format_frame(PROTO, d) == (
        "1.500000 node 2 TelemetryD Seq=7 State=Stopping FaultCode=TravelLimit "
        "flags=TravelBrake,SetpointLimited Position=0.125 m")


class _Link:
    proto = PROTO
    tx_counts: dict = {}
    rx_counts: dict = {}
    drain_s = 0.5
    drained = 0
    unread = None
    rx_buffer_bytes = None


def _link():
    return _Link()


def _info():
    return {"node": 1, "bus": "virtual", "scenario": "sine", "scenario_text": "",
            "rate_hz": 100.0, "duration_s": 0.2, "stop_mode": "disable", "log": None,
            "stop_reason": "duration reached"}
