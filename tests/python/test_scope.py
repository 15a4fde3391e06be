"""epac-master scope against a live SIL: the PNG frames (matplotlib's Agg
backend, no display) of a run that ends silent, the watchdog's Fault and
the freeze on it, judged by what they show: the data of the lines
matplotlib drew (each frame's JSON) and the line colours in the PNG's
pixels. The watchdog (3 s) trips 3 s of drive time after the run's last
set-point, so a 10 s window holds the run whatever the load."""
import json
import subprocess
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest

from test_field_use import BIN, WAIT_S, live  # noqa: F401 (live: the fixture)
from waiting import wait_until

WINDOW_S = 10.0
WATCHDOG_MS = 3000


def frames(folder):
    return sorted(folder.glob("frame-*.json"))


def colour_pixels(png, hex_colour, tol=0.08):
    img = matplotlib.image.imread(str(png))[..., :3]
    rgb = np.array([int(hex_colour[i:i + 2], 16) / 255 for i in (1, 3, 5)])
    return int(np.count_nonzero(np.all(np.abs(img - rgb) < tol, axis=-1)))


def test_scope_frames_of_a_run_freeze_on_the_watchdogs_fault(live, tmp_path):
    out = tmp_path / "scope"
    live.master("param", "write", "watchdog_ms", WATCHDOG_MS, check=0)
    env_free = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path), "MPLBACKEND": "Agg"}
    scope = subprocess.Popen([str(BIN / "epac-master"), *live.bus_args, "scope", "--png",
                              str(out), "--window", str(WINDOW_S), "--duration", "300"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             env=env_free)
    try:
        assert wait_until(lambda: len(frames(out)) >= 1, WAIT_S), scope.stderr.read()
        live.master("run", "--scenario", "sine:0.5:5", "--duration", "2", "--stop-mode",
                    "silent", "--timeout", "30", check=0)
        assert wait_until(lambda: scope.poll() is not None, WAIT_S)
        stdout, stderr = scope.communicate()
    finally:
        if scope.poll() is None:
            scope.kill()
    assert scope.returncode == 0, stderr
    assert "frozen on Fault (Watchdog)" in stdout
    docs = [json.loads(p.read_text()) for p in frames(out)]
    last = docs[-1]
    # the freeze: the last frame, titled so, the window ending at the stop
    assert last["frozen"]["state"] == "Fault" and last["frozen"]["fault"] == "Watchdog"
    assert last["title"].startswith("FROZEN on Fault (Watchdog)")
    lo, hi = last["xlim"]
    assert hi == pytest.approx(last["frozen"]["t_s"], abs=1e-6)
    assert hi - lo == pytest.approx(WINDOW_S, abs=1e-6)
    for name, line in last["lines"].items():
        assert line["t"], name
        assert min(line["t"]) >= lo - 0.05 and max(line["t"]) <= hi + 1e-6, name
    # the data: the run's sine tracked while enabled, then the stop
    state = np.array(last["lines"]["state"]["y"])
    assert state[-1] == 3 and 1 in state
    vd = np.array(last["lines"]["vd"]["y"])
    e = np.array(last["lines"]["e"]["y"])
    v = np.array(last["lines"]["v"]["y"])
    np.testing.assert_allclose(e, v - vd, atol=1e-6)
    enabled = state == 1
    assert 0.3 < np.max(np.abs(vd[enabled])) < 0.51          # the 0.5 m/s sine
    assert np.max(np.abs(e[enabled])) < 0.1
    # the window rolled before the freeze
    assert any(d["frozen"] is None and d["xlim"][1] < hi - 0.2 for d in docs)
    # the PNG shows the lines: v (C0) and v_d (C1) drawn in their colours
    png = frames(out)[-1].with_suffix(".png")
    assert colour_pixels(png, "#1f77b4") > 50         # v, partly under the dashed v_d
    assert colour_pixels(png, "#ff7f0e") > 50
    assert colour_pixels(png, "#d62728") > 200       # e, and the freeze's red line


def test_scope_without_telemetry_is_an_error(tmp_path, live):
    live.master("param", "write", "telemetry_hz", "0", check=0)
    proc = subprocess.run([str(BIN / "epac-master"), *live.bus_args, "scope", "--png",
                           str(tmp_path / "s"), "--timeout", "1"], capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 4 and "sends no telemetry" in proc.stderr
