"""epac-log on logs the SIL itself produces: the report's figures agree with
the SIL's summary.json (telemetry is the 1 kHz loop sampled at 100 Hz, so
within a tolerance), nothing is lost on a clean run, and frames removed from
a real log are found exactly (count and position)."""
import csv
import json
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SIL = ROOT / "build" / "bin" / "epac-sil"
EPAC_LOG = ROOT / ".venv" / "bin" / "epac-log"

REL_TOL_RMS = 0.05     # 100 Hz samples of a 1 kHz loop: a few percent
REL_TOL_MAX = 0.05
ABS_TOL_ALPHA = 2e-6   # AlphaHat is sent in steps of 1e-6
WIRE_RESOLUTION_M_PER_S = 2e-5


def sil(out, *args):
    subprocess.run([str(SIL), "--paper", "--out", str(out), *map(str, args)], check=True,
                   capture_output=True)
    return json.loads((out / "summary.json").read_text())


def report(log, *args):
    proc = subprocess.run([str(EPAC_LOG), "report", str(log), "--json", "-", "-q",
                           *map(str, args)], check=True, capture_output=True, text=True)
    return json.loads(proc.stdout)


@pytest.mark.parametrize("scenario, extra", [
    ("sine", []),
    ("square", ["--edge-window", "0.2"]),
    ("sine:2:3", []),
])
def test_report_agrees_with_summary(tmp_path, scenario, extra):
    s = sil(tmp_path, "--scenario", scenario, "--duration", "5")
    r = report(tmp_path / "bus.log", "--t-start", "1", *extra)
    m = s["metrics"]
    t = r["tracking"]
    print(f"{scenario}: log RMS {t['rms_error_m_per_s']:.6f} vs SIL {m['rms_err_m_per_s']:.6f}; "
          f"max {t['max_error_m_per_s']:.6f} vs {m['max_err_m_per_s']:.6f}")
    assert t["rms_error_m_per_s"] == pytest.approx(m["rms_err_m_per_s"], rel=REL_TOL_RMS)
    assert t["max_error_m_per_s"] == pytest.approx(m["max_err_m_per_s"], rel=REL_TOL_MAX)
    # a subset of the samples, up to the wire's resolution (Vd in 1e-5 m/s
    # steps, V in float32)
    assert t["max_error_m_per_s"] <= m["max_err_m_per_s"] + WIRE_RESOLUTION_M_PER_S
    # the last telemetry sample is the one of t = 4.99 s (samples at 0, 10, 20 ... ms)
    with open(tmp_path / "trace.csv", newline="") as f:
        at = {round(float(row["t"]), 6): row for row in csv.DictReader(f)}
    assert r["alpha_hat"]["final"] == pytest.approx(float(at[4.99]["ahat"]), abs=ABS_TOL_ALPHA)
    # nothing lost, and the log holds every frame the SIL put on the bus
    assert r["telemetry"]["seq_gaps"] == 0 and r["telemetry"]["frames_lost"] == 0
    assert r["frames"] == s["bus"]["frames_on_bus"]
    # a sample is TelemetryA, B, C and D (protocol 4), one Seq
    assert r["telemetry"]["frames"] == 4 * s["bus"]["telemetry_samples"]
    assert r["telemetry"]["per_message"]["TelemetryD"]["frames"] == s["bus"]["telemetry_samples"]
    # every sample's state is its TelemetryD's: enabled throughout (the
    # in-process master enables at once)
    assert r["tracking"]["state_source"] == "TelemetryD"
    assert [x["name"] for x in r["sample_states"]] == ["OperationEnabled"]
    assert r["axis"]["samples"] == s["bus"]["telemetry_samples"]
    assert r["heartbeat"]["late"] == 0
    assert [x["name"] for x in r["states"]] == ["OperationEnabled"]
    assert r["faults"] == []


def test_frames_removed_from_a_sil_log_are_found_exactly(tmp_path):
    sil(tmp_path, "--duration", "4")
    lines = (tmp_path / "bus.log").read_text().splitlines()
    tel_a = [i for i, l in enumerate(lines) if " inproc0 028#" in l]
    # drop TelemetryA samples number 50, 51 and 52 (one gap of 3) and 200 (a gap of 1)
    drop = {tel_a[50], tel_a[51], tel_a[52], tel_a[200]}
    cut = tmp_path / "cut.log"
    cut.write_text("\n".join(l for i, l in enumerate(lines) if i not in drop) + "\n")
    r = report(cut)
    per = r["telemetry"]["per_message"]
    assert per["TelemetryA"]["seq_gaps"] == 2 and per["TelemetryA"]["frames_lost"] == 4
    assert per["TelemetryB"]["frames_lost"] == 0 and per["TelemetryC"]["frames_lost"] == 0
    gaps = [g for g in r["telemetry"]["gaps"] if g["message"] == "TelemetryA"]
    assert [g["lost"] for g in gaps] == [3, 1]
    # positions: the frames after the gaps are samples 53 and 201, at 10 ms each
    assert gaps[0]["t_s"] == pytest.approx(0.53, abs=1e-6)
    assert gaps[1]["t_s"] == pytest.approx(2.01, abs=1e-6)
    assert gaps[0]["seq"] == 53 % 256 and gaps[1]["seq"] == 201 % 256
