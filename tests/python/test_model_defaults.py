"""The paper's default parameters are written once, in
firmware/include/epac/epac_defaults.h: the Python tools read them from there
(epac_tools.model), and the SIL binary built from the same header reports
the same numbers in summary.json."""
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from epac_tools import model
from epac_tools.errors import BadInput

ROOT = Path(__file__).resolve().parents[2]
HEADER = ROOT / "firmware" / "include" / "epac" / "epac_defaults.h"
SIL = ROOT / "build" / "bin" / "epac-sil"


def header_values(path=HEADER):
    """The header's numbers, read here without epac_tools (a plain scan of
    its '#define EPAC_DEFAULT_NAME value' lines)."""
    out = {}
    for line in path.read_text(encoding="utf-8").splitlines():
        m = re.match(r"#define EPAC_DEFAULT_([A-Z0-9_]+) +([-+0-9.eE]+)", line)
        if m:
            out[m.group(1).lower()] = float(m.group(2))
    return out


def test_python_defaults_are_the_headers():
    values = header_values()
    assert set(model.PARAM_NAMES) <= set(values)
    assert model.PAPER.as_dict() == {n: values[n] for n in model.PARAM_NAMES}
    for spec in model.PARAM_SPECS:
        assert spec.default == values[spec.name]
    assert model.firmware_defaults() == values          # alpha_hat0, ko_sign too


def test_python_defaults_are_what_the_sil_runs_with(tmp_path):
    if not SIL.exists():
        pytest.fail(f"{SIL} missing: run make build/bin/epac-sil first")
    subprocess.run([str(SIL), "--paper", "--duration", "0.01", "--out", str(tmp_path)],
                   check=True, capture_output=True)
    params = json.loads((tmp_path / "summary.json").read_text())["params"]
    params = params.get("start", params)      # if start/end values are reported apart
    paper = model.PAPER.as_dict()
    for name, value in paper.items():
        # the firmware runs in float32 (summary.json prints 9 digits: exact)
        assert np.float32(params[name]) == np.float32(value), name
    for name in ("m", "sigma0", "sigma1", "sigma2", "fc", "fs", "vs", "kba"):
        # the plant in double, printed with 9 significant digits
        assert params[f"plant.{name}"] == pytest.approx(paper[name], rel=1e-9), name
    extra = model.firmware_defaults()
    assert params["alpha_hat0"] == extra["alpha_hat0"]
    assert params["ko_sign"] == extra["ko_sign"]


def _gains_json(env, cwd=ROOT, extra_path=None):
    env = dict(os.environ, **env)
    if extra_path is not None:
        env["PYTHONPATH"] = str(extra_path)
    return subprocess.run([sys.executable, "-m", "epac_tools.gains", "--json", "-"],
                          capture_output=True, text=True, env=env, cwd=cwd)


def test_env_override_is_read(tmp_path):
    text = HEADER.read_text(encoding="utf-8").replace(
        "#define EPAC_DEFAULT_M 10.0", "#define EPAC_DEFAULT_M 12.5")
    assert "EPAC_DEFAULT_M 12.5" in text
    other = tmp_path / "epac_defaults.h"
    other.write_text(text, encoding="utf-8")
    proc = _gains_json({"EPAC_DEFAULTS": str(other)})
    assert proc.returncode in (0, 1), proc.stderr
    assert json.loads(proc.stdout)["params"]["m"] == 12.5


def test_missing_or_bad_header_is_a_clear_error(tmp_path):
    proc = _gains_json({"EPAC_DEFAULTS": str(tmp_path / "nope.h")})
    assert proc.returncode == 2
    assert proc.stderr.startswith(f"epac-gains: error: {tmp_path / 'nope.h'} "
                                  "($EPAC_DEFAULTS): defaults header not found")
    # the package outside any checkout, no variable: every place tried is named
    pkg = tmp_path / "pkg"
    shutil.copytree(Path(model.__file__).parent, pkg / "epac_tools",
                    ignore=shutil.ignore_patterns("__pycache__"))
    env = {k: v for k, v in os.environ.items() if k != "EPAC_DEFAULTS"}
    proc = subprocess.run([sys.executable, "-m", "epac_tools.gains"], capture_output=True,
                          text=True, env=dict(env, PYTHONPATH=str(pkg)), cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert "epac_defaults.h not found (set $EPAC_DEFAULTS=PATH); tried: " in proc.stderr
    assert str(pkg / "firmware" / "include" / "epac" / "epac_defaults.h") in proc.stderr
    assert "Traceback" not in proc.stderr
    # a value that is not a plain literal names the file and line
    bad = tmp_path / "bad.h"
    bad.write_text("/* x */\n#define EPAC_DEFAULT_M 10.0f\n", encoding="utf-8")
    with pytest.raises(BadInput, match=r"bad.h:2: EPAC_DEFAULT_M must be a plain decimal"):
        model.read_defaults(bad)
    twice = tmp_path / "twice.h"
    twice.write_text("#define EPAC_DEFAULT_K 1\n#define EPAC_DEFAULT_K 2\n")
    with pytest.raises(BadInput, match=r"twice.h:2: EPAC_DEFAULT_K defined twice"):
        model.read_defaults(twice)


def test_a_header_without_a_parameter_is_refused(tmp_path, monkeypatch):
    short = tmp_path / "short.h"
    short.write_text("\n".join(line for line in HEADER.read_text().splitlines()
                               if "EPAC_DEFAULT_GAMMA" not in line) + "\n")
    monkeypatch.setenv("EPAC_DEFAULTS", str(short))
    model.firmware_defaults.cache_clear()
    try:
        with pytest.raises(BadInput, match=r"short.h: no EPAC_DEFAULT_ line for GAMMA"):
            model.firmware_defaults()
    finally:
        monkeypatch.delenv("EPAC_DEFAULTS")
        model.firmware_defaults.cache_clear()
    assert model.firmware_defaults()["gamma"] == header_values()["gamma"]
