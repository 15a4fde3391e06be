"""A live SIL on socketcand for the tests of the tools that talk to a drive
(epac-ident run and apply): started on a free port, stopped after."""

from __future__ import annotations

import signal
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SIL = ROOT / "build" / "bin" / "epac-sil"
IDENT = ROOT / ".venv" / "bin" / "epac-ident"
WAIT_S = 60.0     # deadline of what must happen (a loaded 2-core machine)

#: a plant with stiff bristles (pre-sliding range 0.75 mm), unlike the paper's
PLANT = {"m": 10.0, "fc": 50.0, "fs": 75.0, "vs": 5e-3, "sigma2": 0.4, "sigma0": 1e5,
         "sigma1": 300.0}


def live_sil(tmp_path: Path, node: int, plant: dict, extra=()):
    """Generator for a fixture: (process, port) of a live SIL of node
    ``node`` on the plant, with the noisy encoder of make compare and a
    parameter store (a file: ParamSave works); ``extra``: more epac-sil
    options (--rtf 10 --keep-step)."""
    if not SIL.exists():
        pytest.fail(f"{SIL} missing: run make first")
    # the SIL's own timeout is a net for a test that never stops it; it
    # outlives the longest of them (an epac-ident run and its fit, 600 s at
    # most), whose drive must still answer at the end
    args = [str(SIL), "--live", "--paper", "--bus", "socketcand:0", "--node", str(node),
            "--timeout", "900", "--set", "sensor.noise=1e-3", "--set", "sensor.res=1e-6",
            "--param-store", str(tmp_path / "store.bin"), "--out", str(tmp_path / "sil")]
    for k, v in plant.items():
        args += ["--set", f"plant.{k}={v}"]
    args += list(extra)
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = proc.stdout.readline()
    assert "live on socketcand:0" in line, line + proc.stderr.read()
    port = int(line.split(" port ")[1].split()[0])
    yield proc, port
    if proc.poll() is None:
        proc.send_signal(signal.SIGCONT)
        proc.kill()
        proc.wait()
