"""The parameter store in the SIL (`epac-sil --param-store PATH`): the drive
loads the file's record at start over the settings it is given, all or
nothing, reports what it found (summary.json "param_store", a
ParamStoreResponse with Op Boot on the bus, the heartbeat's
FlagParamStoreBad), and a ParamSave over the bus writes the file, which the
next run loads.  The record format (firmware/include/epac/epac_pstore.h) is
written and read here by an independent implementation (zlib's CRC-32 is
the same IEEE 802.3 CRC)."""
import json
import signal
import struct
import subprocess
import time
import zlib
from pathlib import Path

import can
import cantools
import pytest

ROOT = Path(__file__).resolve().parents[2]
SIL = ROOT / "build" / "bin" / "epac-sil"
DBC = cantools.database.load_file(str(ROOT / "firmware" / "protocol" / "epac.dbc"))
MAGIC = 0x53504145
PARAM_IDS = {str(c): n for n, c in DBC.get_message_by_name("ParamWrite")
             .get_signal_by_name("ParamId").choices.items()}


def encode_record(entries, seq=1):
    """entries: [(name or id, value)] -> record bytes"""
    body = struct.pack("<IHHI", MAGIC, 1, len(entries), seq)
    for name, value in entries:
        pid = PARAM_IDS[name] if isinstance(name, str) else name
        body += struct.pack("<HHf", pid, 0, value)
    return body + struct.pack("<I", zlib.crc32(body))


def decode_record(data):
    magic, fmt, n, seq = struct.unpack_from("<IHHI", data, 0)
    assert magic == MAGIC and fmt == 1
    body = data[:12 + 8 * n]
    assert struct.unpack_from("<I", data, 12 + 8 * n)[0] == zlib.crc32(body), "CRC"
    names = {v: k for k, v in PARAM_IDS.items()}
    out = {}
    for i in range(n):
        pid, res, value = struct.unpack_from("<HHf", data, 12 + 8 * i)
        assert res == 0
        out[names[pid]] = value
    return seq, out


def run_batch(tmp_path, store, *extra):
    out = tmp_path / "run"
    proc = subprocess.run([str(SIL), "--paper", "--scenario", "sine:1:5", "--duration", "0.5",
                           "--param-store", str(store), "--out", str(out), *map(str, extra)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return json.loads((out / "summary.json").read_text()), out / "bus.log"


def frames(log, name):
    """Decoded frames of message `name` (node 1) in a candump log, streamed."""
    fid = DBC.get_message_by_name(name).frame_id
    for m in can.LogReader(str(log)):
        if m.arbitration_id == fid:
            yield DBC.decode_message(fid, m.data, decode_choices=False)


@pytest.fixture(scope="module", autouse=True)
def binary():
    if not SIL.exists():
        pytest.fail(f"{SIL} is missing: run `make` first (make test does)")


def test_a_stored_record_replaces_the_settings_at_start(tmp_path):
    store = tmp_path / "params.rec"
    store.write_bytes(encode_record([("k", 50.0), ("watchdog_ms", 250.0)], seq=7))
    s, log = run_batch(tmp_path, store)
    assert s["params"]["k"] == 50 and s["params"]["watchdog_ms"] == 250
    assert s["params"]["gamma"] == pytest.approx(0.1)       # what it does not name stays
    ps = s["param_store"]
    assert ps["boot"] == "Ok" and ps["boot_seq"] == 7 and ps["boot_count"] == 2
    assert ps["store_bad_end"] is False and ps["file_writes"] == 0
    boot = list(frames(log, "ParamStoreResponse"))
    assert len(boot) == 1 and boot[0]["Op"] == 2 and boot[0]["Status"] == 0
    assert boot[0]["Seq"] == 7 and boot[0]["Count"] == 2
    assert all(hb["FlagParamStoreBad"] == 0 for hb in frames(log, "Heartbeat"))


def test_a_damaged_record_leaves_the_settings_and_is_reported(tmp_path):
    rec = bytearray(encode_record([("k", 50.0)]))
    rec[14] ^= 0x04                                        # one bit of an entry
    store = tmp_path / "params.rec"
    store.write_bytes(bytes(rec))
    s, log = run_batch(tmp_path, store)
    assert s["params"]["k"] == 100                          # the paper's default
    assert s["param_store"]["boot"] == "Corrupt" and s["param_store"]["store_bad_end"] is True
    assert [f["Status"] for f in frames(log, "ParamStoreResponse")] == [4]
    hbs = list(frames(log, "Heartbeat"))
    assert hbs and all(hb["FlagParamStoreBad"] == 1 for hb in hbs)
    assert store.read_bytes() == bytes(rec)                 # never written by a load


def test_a_record_validation_refuses_changes_nothing(tmp_path):
    store = tmp_path / "params.rec"
    store.write_bytes(encode_record([("k", 50.0), ("l2", 2.0)]))   # l2 < 1 is required
    s, log = run_batch(tmp_path, store)
    assert s["params"]["k"] == 100 and s["params"]["l2"] != 2.0
    assert s["param_store"]["boot"] == "Invalid" and s["param_store"]["boot_bad_param"] == "l2"
    (r,) = frames(log, "ParamStoreResponse")
    assert r["Status"] == 5 and r["BadParamId"] == PARAM_IDS["l2"]


def test_a_missing_file_is_an_empty_store(tmp_path):
    store = tmp_path / "none.rec"
    s, log = run_batch(tmp_path, store, "--set", "k=60")
    assert s["params"]["k"] == 60
    assert s["param_store"]["boot"] == "Empty" and s["param_store"]["store_bad_end"] is False
    assert [f["Status"] for f in frames(log, "ParamStoreResponse")] == [3]
    assert not store.exists()
    # without --param-store: no store, no report, no summary block
    out = tmp_path / "plain"
    subprocess.run([str(SIL), "--paper", "--duration", "0.2", "--out", str(out)], check=True,
                   capture_output=True)
    assert "param_store" not in json.loads((out / "summary.json").read_text())
    assert not list(frames(out / "bus.log", "ParamStoreResponse"))


def _client(port):
    return can.Bus(interface="socketcand", host="127.0.0.1", port=port, channel="can0")


def _send(bus, name, node, **signals):
    msg = DBC.get_message_by_name(name)
    bus.send(can.Message(arbitration_id=(node << 5) | (msg.frame_id & 0x1F),
                         is_extended_id=False, data=msg.encode(signals) if msg.length else b""))


def _await(bus, name, node, timeout_s=20.0):
    want = (node << 5) | (DBC.get_message_by_name(name).frame_id & 0x1F)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        m = bus.recv(timeout=0.5)
        if m is not None and m.arbitration_id == want:
            return DBC.decode_message((1 << 5) | (want & 0x1F), m.data, decode_choices=False)
    raise AssertionError(f"no {name} within {timeout_s} s")


def test_param_save_over_the_bus_then_the_next_start_loads_it(tmp_path):
    """Live over socketcand: ParamWrite k=50, ParamSave -> the file holds a
    record (read back here: 41 parameters, all but dt and node_id; k = 50,
    sequence 1); ParamSave while enabled is refused and the file stays; the next run loads k = 50."""
    node = 4
    store = tmp_path / "params.rec"
    out = tmp_path / "live"
    proc = subprocess.Popen([str(SIL), "--live", "--paper", "--bus", "socketcand:0", "--node",
                             str(node), "--timeout", "120", "--param-store", str(store),
                             "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        assert "live on socketcand:0" in line, line + proc.stderr.read()
        port = int(line.split(" port ")[1].split()[0])
        with _client(port) as bus:
            _send(bus, "ParamWrite", node, ParamId=PARAM_IDS["k"], Value=50.0)
            assert _await(bus, "ParamResponse", node)["Status"] == 0
            _send(bus, "ParamSave", node)
            r = _await(bus, "ParamStoreResponse", node)
            assert (r["Op"], r["Status"], r["Count"], r["Seq"]) == (0, 0, 41, 1)
            seq, values = decode_record(store.read_bytes())
            assert seq == 1 and len(values) == 41 and values["k"] == 50.0
            assert "dt" not in values and "node_id" not in values
            saved = store.read_bytes()
            # enabled: refused, answered, the file untouched
            _send(bus, "Command", node, Command=1)
            _send(bus, "SetVelocity", node, Vd=0.0, VdDot=0.0)
            _send(bus, "ParamSave", node)
            r = _await(bus, "ParamStoreResponse", node)
            assert (r["Op"], r["Status"]) == (0, 1)
            _send(bus, "Command", node, Command=2)
            assert store.read_bytes() == saved
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=30)
    assert proc.returncode == 0, proc.stderr.read()
    s = json.loads((out / "summary.json").read_text())
    assert s["param_store"]["saves"] == 1 and s["param_store"]["file_writes"] == 1
    again, _ = run_batch(tmp_path, store)
    assert again["params"]["k"] == 50 and again["param_store"]["boot_seq"] == 1


def test_epac_master_saves_loads_and_reads_the_port_status(tmp_path):
    """The same through the tool a user has: epac-master param save / load
    and port-status against a live drive over socketcand."""
    from epac_tools import master
    node = 6
    store = tmp_path / "params.rec"
    proc = subprocess.Popen([str(SIL), "--live", "--paper", "--bus", "socketcand:0", "--node",
                             str(node), "--timeout", "120", "--param-store", str(store),
                             "--out", str(tmp_path / "live")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        assert "live on socketcand:0" in line, line + proc.stderr.read()
        port = int(line.split(" port ")[1].split()[0])
        bus = ["-i", "socketcand", "-c", "can0", "--bus-kwargs", "host=127.0.0.1", f"port={port}"]
        opts = ["--node", str(node), "--timeout", "20"]
        # nothing stored yet: load says Empty, exit 6
        assert master.run([*bus, "param", "load", *opts]) == master.EXIT_PARAM
        assert master.run([*bus, "param", "write", "k", "40", *opts]) == 0
        assert master.run([*bus, "param", "save", *opts]) == 0
        assert decode_record(store.read_bytes())[1]["k"] == 40.0
        assert master.run([*bus, "param", "write", "k", "70", *opts]) == 0
        assert master.run([*bus, "param", "load", *opts]) == 0
        assert master.run([*bus, "port-status", *opts]) == 0
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=30)
    assert proc.returncode == 0
    s = json.loads((tmp_path / "live" / "summary.json").read_text())
    assert s["params_end"]["k"] == 40                      # the load put it back
    assert s["param_store"]["saves"] == 1 and s["param_store"]["loads"] == 1
