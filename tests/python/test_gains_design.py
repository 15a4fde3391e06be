"""epac-gains design, and every epac-gains check through the firmware's own
validation (fwcheck -> sil.validate -> the drive's epac_settings_validate in
build/host/libepacsil.so): what the tool calls valid the drive accepts."""
import json

import pytest

from epac_tools import fwcheck, gains, model, sil
from epac_tools.commands import param_unit


def run_cli(argv, capsys):
    status = gains.run(argv)
    out, err = capsys.readouterr()
    return status, out, err


@pytest.mark.parametrize("argv, bad", [(["--k", "2000"], "dt"),
                                       (["--m", "2", "--gamma", "150"], "gamma")])
def test_the_check_fails_what_the_drive_refuses(argv, bad, capsys):
    status, out, _ = run_cli(argv, capsys)
    assert status == 1
    assert f"invalid firmware parameter '{bad}'" in out
    assert "verdict: FAIL (firmware refuses" in out
    # the drive itself (its validation, over its defaults) says the same
    values = {**model.PAPER.as_dict(), **{argv[i][2:]: float(argv[i + 1])
                                           for i in range(0, len(argv), 2)}}
    assert sil.validate(values)["bad"] == bad


def test_the_paper_passes_and_set_reaches_the_firmware(capsys):
    assert run_cli([], capsys)[0] == 0
    # a 10 kHz drive: the same gains still valid; k dt with dt = 0.1 ms
    status, out, _ = run_cli(["--set", "dt=1e-4"], capsys)
    assert status == 0 and "k dt = 0.01 <= 1: ok" in out
    status, out, _ = run_cli(["--set", "nonsense=1"], capsys)
    assert status == 1 and "'nonsense' is not a firmware parameter" in out


def test_units_are_the_parameter_tables():
    for spec in model.PARAM_SPECS:
        table = sil.param_info(spec.name)["unit"]
        assert spec.unit == table or (spec.unit == "1" and table == "-"), spec.name
    assert "dimensionless" not in gains.build_parser().format_help().split("gamma")[1][:80]
    for name in ("ki", "v_max", "a_max", "watchdog_ms", "enc_res"):
        assert param_unit(name) == sil.param_info(name)["unit"], name


@pytest.mark.parametrize("m", [2.0, 10.0, 50.0])
def test_design_passes_the_firmware_and_runs(m, capsys, tmp_path):
    out_json = tmp_path / "d.json"
    status, out, err = run_cli(["design", "--m", str(m), "--json", str(out_json)], capsys)
    assert status == 0, out + err
    assert "verdict: PASS" in out and "the drive accepts these values" in out
    doc = json.loads(out_json.read_text())
    values = doc["values"]
    assert set(values) >= {"l1", "l2", "k", "ko", "gamma", "ki"}
    # the observer follows the plant: one pole on -sigma0/sigma1, the other
    # five times the plant's fastest figure (not the paper's -0.23 1/s)
    poles = sorted(p[0] for p in doc["observer_poles"])
    assert poles[1] == pytest.approx(-100.0 / 10.0)
    assert poles[0] == pytest.approx(-5 * max(10.0, 10.4 / m))
    assert doc["pi"]["margins"]["pm_deg"] == pytest.approx(45.0, abs=0.01)
    # the drive accepts the set, and a SIL run with it tracks
    check = sil.validate({**values, "dt": doc["dt_s"]})
    assert check["ok"], check
    for mode in ("adaptive", "pi"):
        r = sil.run(scenario="sine:1:5", duration=3, mode=mode, params=values, trace=False)
        assert r["status"] == "ok", r["reason"]
        assert r["metrics"]["rms_err_m_per_s"] < 0.01


def test_design_keeps_a_lagging_actuator_in_margin(capsys):
    status, out, _ = run_cli(["design", "--tau", "0.05", "--json", "-"], capsys)
    assert status == 0
    doc = json.loads(out)
    assert doc["pi"]["margins"]["pm_deg"] == pytest.approx(45.0, abs=0.01)
    assert doc["values"]["k"] < 100.0         # k = 0.1/dt would leave no margin
    assert any("exceeds" in n for n in doc["notes"])


def test_design_emits_param_write_lines(capsys, tmp_path):
    status, out, err = run_cli(["design", "--m", "2", "--emit"], capsys)
    assert status == 0 and err == "epac-gains design: verdict: PASS\n"
    names = [line.split()[1] for line in out.splitlines()]
    assert names == ["m", "sigma0", "sigma1", "sigma2", "fc", "fs", "vs", "kba",
                     "l1", "l2", "k", "ko", "gamma", "ki"]
    # what design proposes, epac-gains checks the same way
    vals = {line.split()[1]: line.split()[2] for line in out.splitlines()}
    argv = [a for n in model.PARAM_NAMES for a in (f"--{n}", vals[n])]
    assert run_cli(argv, capsys)[0] == 0


def test_design_refuses_bad_input(capsys):
    status, _, err = run_cli(["design", "--m", "-1"], capsys)
    assert status == 2 and "m (moving mass) must be > 0" in err
    status, _, err = run_cli(["design", "--na", "2"], capsys)
    assert status == 2 and "--na must be < 1" in err


def test_fwcheck_names_the_failing_bound():
    res = fwcheck.check({"k": 2000})
    assert not res.ok and res.bad == "dt"
    assert "k dt = 2, must be <= 1" in res.verdict_reason()
