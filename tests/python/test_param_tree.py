"""epac-master's parameter tree against a live SIL over socketcand (the
drive's defaults, a parameter store): a refusal names the constraint and
its bound, an atomic apply with a bad middle entry leaves every parameter
as it was, backup then restore round-trips bit exact, the factory reset, a
set another master left open (refused writes that name the way out, the
abort) and a set an Enable discards; and the pieces of
epac_tools.paramtree that need no bus.

Every check is on what the drive answered, never on time: each command has
generous deadlines (--timeout 5, 120 s per process) for a loaded machine.
"""

from __future__ import annotations

import json
import re
import struct
import subprocess
import threading
import time
from pathlib import Path

import can
import pytest

from epac_tools import paramtree
from epac_tools.protocol import Protocol
from live_sil import PLANT, live_sil

ROOT = Path(__file__).resolve().parents[2]
MASTER = ROOT / ".venv" / "bin" / "epac-master"
NODE = 6
PROC_S = 120.0


@pytest.fixture
def live(tmp_path):
    yield from live_sil(tmp_path, NODE, PLANT)


def master(port: int, *argv: str) -> subprocess.CompletedProcess:
    bus = ["-i", "socketcand", "-c", "can0", "--bus-kwargs", "host=127.0.0.1", f"port={port}"]
    return subprocess.run([str(MASTER), *bus, *argv, "--node", str(NODE), "--timeout", "5"],
                          capture_output=True, text=True, timeout=PROC_S)


def ok(r: subprocess.CompletedProcess) -> str:
    assert r.returncode == 0, r.stdout + r.stderr
    return r.stdout


def listing(port: int) -> dict[str, bytes]:
    """Every parameter's float32 bits, from param list --json."""
    rows = json.loads(ok(master(port, "param", "list", "--json")))
    return {r["name"]: struct.pack("<f", r["value"]) for r in rows}


def value_of(port: int, name: str) -> float:
    out = ok(master(port, "param", "read", name))
    return float(out.split(", value ")[1].split()[0])


def test_a_refusal_names_the_constraint_and_its_bound(live, tmp_path):
    """With gamma 150 (stable for m = 10 at
    v_max 2 m/s), m = 2 is refused as Unstable, naming gamma and its bound
    N_a < 1 sets: gamma < k / (dt (sigma1/m)^2 phi_max^2) = 62.5 s/m^2."""
    _, port = live
    # the SIL runs the paper's set-up (v_max off: the bounds assume 80 m/s);
    # v_max and gamma in one set (gamma 150 alone is unstable at 80 m/s)
    ok(master(port, "param", "apply", str(_file(tmp_path / "g.txt", "gamma 150", "v_max 2"))))
    r = master(port, "param", "write", "m", "2")
    assert r.returncode == 6, r.stdout + r.stderr
    assert "Unstable" in r.stderr and "gamma 150 with m 2" in r.stderr, r.stderr
    bound = float(re.search(r"gamma must be < ([0-9.e+-]+) s/m\^2", r.stderr).group(1))
    phi = 200.0 * 2.0 / 50.0                      # f_M v_max / f_m
    assert bound == pytest.approx(100.0 / (1e-3 * (10.0 / 2.0) ** 2 * phi ** 2), rel=1e-5)
    assert "eq. (17)" in r.stderr
    assert value_of(port, "m") == 10.0            # refused: m as it was
    # a value out of its own range states the range
    r = master(port, "param", "write", "kba", "1.5")
    assert r.returncode == 6 and "OutOfRange" in r.stderr
    assert "kba must be < 1" in r.stderr and "range (0, 1)" in r.stderr, r.stderr
    # a refusal in a state says the command that gets out of it
    ok(master(port, "estop"))
    r = master(port, "param", "apply", str(_file(tmp_path / "k.txt", "k 50")))
    assert r.returncode == 6 and "RefusedInState" in r.stderr
    assert f"epac-master clear --node {NODE}" in r.stderr, r.stderr
    ok(master(port, "clear"))


def _file(path: Path, *lines: str) -> Path:
    path.write_text("".join(f"param-write {line}\n" for line in lines))
    return path


def test_atomic_apply_with_a_bad_middle_entry_changes_nothing(live, tmp_path):
    _, port = live
    before = listing(port)
    bad = _file(tmp_path / "gains_k2000.txt", "l1 20", "l2 0.5", "k 2000", "ko 5")
    r = master(port, "param", "apply", str(bad))
    assert r.returncode == 6, r.stdout + r.stderr
    assert "gains_k2000.txt:3" in r.stderr and "k must be <= 1/dt = 1000 1/s" in r.stderr
    assert "nothing was applied" in r.stderr, r.stderr
    assert listing(port) == before                # every parameter, bit for bit
    # one refused by its own range in the middle: the set is aborted
    bad = _file(tmp_path / "bad.txt", "l1 20", "sigma0 -1", "ko 5")
    r = master(port, "param", "apply", str(bad))
    assert r.returncode == 6 and "bad.txt:2" in r.stderr and "sigma0 must be >= 0.001" \
        in r.stderr, r.stderr
    assert listing(port) == before
    # order-proof: m before gamma, with a gamma in force too high for m = 2
    ok(master(port, "param", "apply", str(_file(tmp_path / "g.txt", "gamma 150", "v_max 2"))))
    good = _file(tmp_path / "emit_all.txt", "m 2", "gamma 0.004")
    assert "2 parameter(s) applied as one atomic set" in ok(master(port, "param", "apply",
                                                                   str(good)))
    assert value_of(port, "m") == 2.0
    assert value_of(port, "gamma") == pytest.approx(0.004)


def test_backup_then_restore_round_trips_bit_exact(live, tmp_path):
    _, port = live
    b1, b2 = tmp_path / "b1.txt", tmp_path / "b2.txt"
    ok(master(port, "param", "backup", str(b1)))
    before = listing(port)
    # values that are no short decimals, drive and board settings among them
    ok(master(port, "param", "apply", str(_file(
        tmp_path / "chg.txt", "gamma 0.0123456789", "l1 13.3333333", "amp_offset_v 1.7",
        "heartbeat_ms 200", "telemetry_hz 250"))))
    assert listing(port) != before
    out = ok(master(port, "param", "restore", str(b1)))
    assert "read back bit exact" in out
    assert listing(port) == before
    ok(master(port, "param", "backup", str(b2)))
    body = [line for line in b1.read_text().splitlines() if not line.startswith("# epac")]
    assert body == [line for line in b2.read_text().splitlines()
                    if not line.startswith("# epac")]
    assert "# read-only: param-write dt 0.001" in body


def test_factory_reset(live, tmp_path):
    _, port = live
    factory = listing(port)                       # the store is empty: the defaults
    # watchdog off: the drive stays enabled without a set-point stream
    ok(master(port, "param", "apply", str(_file(tmp_path / "c.txt", "k 60", "heartbeat_ms 250",
                                                "enc_res 2e-6", "watchdog_ms 0"))))
    ok(master(port, "param", "save"))
    assert listing(port) != factory
    ok(master(port, "enable"))                    # refused while not disabled
    r = master(port, "param", "defaults")
    assert r.returncode == 6 and "RefusedInState" in r.stderr, r.stdout + r.stderr
    assert f"epac-master disable --node {NODE}" in r.stderr, r.stderr   # the way out
    ok(master(port, "disable"))
    out = ok(master(port, "param", "defaults"))
    assert "factory defaults in force" in out
    assert listing(port) == factory
    # the store still holds the saved set: a load brings it back
    ok(master(port, "param", "load"))
    assert value_of(port, "k") == 60.0


class StageKeeper(threading.Thread):
    """Another master on the bus with an atomic set open: Begin, then k =
    50 staged again every 0.5 s, so that the set never goes stale however
    slowly the machine runs epac-master meanwhile."""

    def __init__(self, port: int):
        super().__init__(daemon=True)
        self.proto = Protocol()
        self.bus = can.Bus(interface="socketcand", host="127.0.0.1", port=port,
                           channel="can0", tcp_tune=True)
        self.halt = threading.Event()

    def send(self, name: str, **signals) -> None:
        self.bus.send(self.proto.encode(name, NODE, signals))

    def answer(self, name: str, timeout_s: float = 30.0) -> dict:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            m = self.bus.recv(timeout=0.5)
            d = self.proto.decode(m) if m is not None else None
            if d is not None and d.name == name and d.node == NODE:
                return d.signals
        raise AssertionError(f"no {name} within {timeout_s} s")

    def run(self) -> None:
        while not self.halt.wait(0.5):
            self.send("ParamStage", ParamId=self.proto.param_ids["k"], Value=50.0)

    def stop(self) -> None:
        self.halt.set()
        if self.ident is not None:   # started
            self.join(5.0)
        self.bus.shutdown()


def test_an_open_set_blocks_writes_until_aborted_and_an_enable_discards_it(live, tmp_path):
    _, port = live
    other = StageKeeper(port)
    try:
        other.send("ParamCommit", Op=0, Count=0)          # Begin
        assert other.answer("ParamCommitResponse")["Status"] == 0
        other.start()
        r = master(port, "param", "write", "sigma2", "0.5")
        assert r.returncode == 6 and "StageOpen" in r.stderr, r.stdout + r.stderr
        assert f"epac-master param abort --node {NODE}" in r.stderr
        r = master(port, "param", "apply", str(_file(tmp_path / "s.txt", "sigma2 0.5")))
        assert r.returncode == 6 and "StageOpen" in r.stderr, r.stdout + r.stderr
        assert "param abort" in r.stderr
        assert "1 staged parameter(s) discarded" in ok(master(port, "param", "abort"))
    finally:
        other.stop()
    assert value_of(port, "k") == 100.0                   # nothing of it applied
    ok(master(port, "param", "write", "sigma2", "0.5"))
    # an Enable discards a set (watchdog off: the drive stays enabled); the
    # Commit that follows is told why, and nothing of the set is in force
    ok(master(port, "param", "write", "watchdog_ms", "0"))
    other = StageKeeper(port)
    try:
        other.send("ParamCommit", Op=0, Count=0)
        assert other.answer("ParamCommitResponse")["Status"] == 0
        other.start()
        ok(master(port, "enable"))
    finally:
        other.stop()
    other = StageKeeper(port)
    try:
        other.send("ParamCommit", Op=1, Count=1)
        a = other.answer("ParamCommitResponse")
    finally:
        other.bus.shutdown()
    proto = Protocol()
    assert proto.status_name(a["Status"]) == "NoStage"
    assert proto.choices("ParamCommitResponse", "Constraint")[a["Constraint"]] == \
        "StageLeftState"
    ok(master(port, "disable"))
    assert value_of(port, "k") == 100.0


# ---------------------------------------------------------------------------
# no bus

def test_exact_text_reads_back_to_the_same_float32():
    for x in (0.1, 1.7, 0.0123456789, 9794.13317662, 1e-9, -3.4e38, 1212.1212):
        f = paramtree.float32(x)
        assert paramtree.float32(float(paramtree.exact_text(f))) == f


def test_the_flag_mirror_matches_the_firmware():
    """paramtree's PF_* are epac_params.h's EPAC_PF_*."""
    text = (ROOT / "firmware" / "include" / "epac" / "epac_params.h").read_text()
    found = dict(re.findall(r"#define EPAC_(PF_[A-Z_]+)\s+(0x[0-9A-Fa-f]+)u", text))
    assert found, "no EPAC_PF_* in epac_params.h"
    for name, value in found.items():
        assert getattr(paramtree, name) == int(value, 16), name


def test_every_constraint_of_the_dbc_has_a_text():
    proto = Protocol()
    names = set(proto.choices("ParamRefusal", "Constraint").values()) - {"None"}
    assert names == set(paramtree.CONSTRAINTS)
    assert proto.choices("ParamCommitResponse", "Constraint") == \
        proto.choices("ParamRefusal", "Constraint")
