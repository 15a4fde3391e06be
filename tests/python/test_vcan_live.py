"""Runs tests/vcan/test_live.py on a real vcan0: directly on a host that has
SocketCAN (vcan0 up, or creatable), else inside the VM of tools/vcan-vm,
else skips, saying what is missing.  CI installs the VM (`.ci/run`)."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
VCAN_VM = ROOT / "tools" / "vcan-vm"
INNER = "tests/vcan/test_live.py"
VM_TIMEOUT_S = 900


def host_has_vcan():
    proc = subprocess.run([sys.executable, str(VCAN_VM), "--host-ok", "--setup", "-q"],
                          capture_output=True, text=True, cwd=ROOT)
    return proc.returncode == 0


def vm_ready():
    proc = subprocess.run([sys.executable, str(VCAN_VM), "--check", "-q"],
                          capture_output=True, text=True, cwd=ROOT)
    return proc.returncode == 0, proc.stdout + proc.stderr


def test_live_drive_on_real_vcan():
    py = str(ROOT / ".venv" / "bin" / "python")
    if host_has_vcan():
        cmd = [py, "-m", "pytest", "-q", "-s", INNER]
        where = "this host's vcan0"
    else:
        ok, why = vm_ready()
        if not ok:
            pytest.skip("SKIPPED the real-vcan test: this kernel has no SocketCAN and the "
                        "vcan VM is not installed (tools/vcan-vm --install): " + why.strip())
        # two vCPUs: the test runs two drives, candump and a Python master at
        # once, which one emulated CPU cannot keep in real time
        cmd = [sys.executable, str(VCAN_VM), "--cpus", "2", "--timeout", str(VM_TIMEOUT_S),
               "--", py, "-m", "pytest", "-q", "-s", INNER]
        where = "vcan0 in the VM (tools/vcan-vm)"
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT,
                          timeout=VM_TIMEOUT_S + 120)
    print(f"--- {INNER} on {where} ---\n{proc.stdout}\n{proc.stderr}")
    assert proc.returncode == 0, f"{INNER} failed on {where}"
    assert " passed" in proc.stdout and " failed" not in proc.stdout
