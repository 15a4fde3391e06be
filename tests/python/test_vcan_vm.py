"""Real SocketCAN (vcan) smoke test, directly or through tools/vcan-vm.

Decision, in order:
  1. tools/have-vcan says vcan0 is usable on this host -> run tests/vcan/smoke.sh here;
  2. else tools/vcan-vm --check finds QEMU, virtme-ng, a kernel with vcan.ko,
     kmod, static busybox -> run it in the VM: tools/vcan-vm -- tests/vcan/smoke.sh;
  3. else skip, saying what is missing and that `tools/vcan-vm --install` installs it.
"""

import os
import pathlib
import re
import shutil
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
VCAN_VM = ROOT / "tools" / "vcan-vm"
HAVE_VCAN = ROOT / "tools" / "have-vcan"
SMOKE = ROOT / "tests" / "vcan" / "smoke.sh"
FRAMES = 20000


def _run(cmd, timeout):
    return subprocess.run([str(c) for c in cmd], cwd=ROOT, stdin=subprocess.DEVNULL,
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                          timeout=timeout)


def _host_has_vcan():
    return _run([HAVE_VCAN], 60).returncode == 0


def _vm_status():
    """(ok, text of --check)."""
    r = _run([VCAN_VM, "--check"], 60)
    return r.returncode == 0, r.stdout + r.stderr


def _can_utils_missing():
    return [t for t in ("cansend", "candump") if shutil.which(t) is None]


@pytest.fixture(scope="module")
def mode():
    if _host_has_vcan():
        return "host"
    ok, text = _vm_status()
    if not ok:
        missing = [ln for ln in text.splitlines() if "MISSING" in ln]
        pytest.skip("no vcan on this host and no VM to get one; missing: %s. "
                    "Install with: tools/vcan-vm --install (needs root; see tests/vcan/README.md)"
                    % "; ".join(" ".join(m.split("(install:")[0].replace("MISSING", "").split())
                                for m in missing))
    return "vm"


def _figures(out):
    figs = {}
    for line in out.splitlines():
        if line.startswith("SMOKE-RESULT python-can "):
            figs.update(dict(re.findall(r"(\w+)=(\S+)", line)))
    return figs


def test_smoke_vcan(mode):
    missing = _can_utils_missing()
    if missing:
        pytest.skip("can-utils missing (%s): apt-get install can-utils" % ", ".join(missing))
    env_frames = str(FRAMES)
    if mode == "host":
        cmd = ["env", "SMOKE_FRAMES=" + env_frames, "bash", SMOKE]
        r = _run(cmd, 600)
    else:
        cmd = [VCAN_VM, "--timeout", "1200", "--env", "SMOKE_FRAMES=" + env_frames, "--", SMOKE]
        r = _run(cmd, 1300)
    report = "cmd: %s\n--- stdout ---\n%s\n--- stderr ---\n%s" % (" ".join(map(str, cmd)), r.stdout, r.stderr)
    print(report)                       # shown by pytest -s or on failure
    assert r.returncode == 0, report
    figs = _figures(r.stdout)
    assert figs, "no SMOKE-RESULT line\n" + report
    assert int(figs["frames"]) == FRAMES
    assert int(figs["received"]) == FRAMES, report
    assert int(figs["drops"]) == 0, report
    for k in ("bad", "dup", "order"):
        assert int(figs[k]) == 0, report
    assert "smoke: 3 passed, 0 failed" in r.stdout


def test_vm_passes_output_exit_code_and_cwd(mode, tmp_path):
    """vcan-vm carries stdout, stderr and the exit code back; cwd is writable."""
    if mode != "vm":
        pytest.skip("host has vcan; the VM is not needed here")
    probe = ROOT / "build" / ("vcan-vm-probe-%d" % os.getpid())
    script = ('echo "out $(pwd)"; echo "err arg=$1" >&2; ip -brief link show vcan1 >/dev/null && '
              'echo two-vcans; echo written > "$2"; exit 7')
    r = _run([VCAN_VM, "--vcan", "2", "--timeout", "600", "--",
              "sh", "-c", script, "sh", "a b'c", str(probe.relative_to(ROOT))], 700)
    try:
        assert r.returncode == 7, r.stdout + r.stderr
        assert "out %s" % ROOT in r.stdout
        assert "two-vcans" in r.stdout
        assert "err arg=a b'c" in r.stderr
        assert probe.read_text().strip() == "written"
    finally:
        if probe.exists():
            probe.unlink()


def test_check_and_have_vcan_run():
    """The prerequisite reports work on any machine (no VM started)."""
    r = _run([VCAN_VM, "--check"], 60)
    assert "vng" in r.stdout and "kernel" in r.stdout and "host" in r.stdout
    assert r.returncode in (0, 111, 112, 113, 114, 115, 116)
    h = _run([HAVE_VCAN], 60)
    assert h.returncode in (0, 1)
    assert h.stdout.startswith(("yes:", "no:"))
