#!/usr/bin/env python3
"""pil_vs_sil.py EPAC_SIL - the processor-in-the-loop run (`epac-sil --pil`:
the drive on the emulated STM32F405, QEMU netduinoplus2) against the host
SIL run (the same firmware built for the host), closed loop on the same
plant, over the same in-process bus and master.

  1. the paper's sine and square, 2.5 s each (--paper: the paper's
     idealised drive): max |du| and max |d alpha_hat| over every tick of
     trace.csv, and every other column, must be 0 (BOUND_U_N, BOUND_ALPHA:
     bit-exact, since the control step calls no libm function on either
     side, epac_expf and epac_fminf, and -std=c11 keeps FMA contraction
     off; trace.csv prints float32 values with 9 significant digits, which
     tells every float32 apart); bus.log must be identical byte for byte,
     summary.json identical but for its "pil" block;
  2. the parameter store through the MCU: a record in the store's file is
     loaded at start by the MCU's drive exactly as by the host's (k = 50;
     traces identical); a damaged one leaves the defaults and is reported;
  3. a ParamSave over socketcand while the PIL target runs live: the MCU's
     record reaches the store's file, which a host SIL run then loads.

No wall-clock figure is judged: every wait is bounded generously (the
machine may be loaded); QEMU only sets how long it takes.
Prints one line per check and "pil-vs-sil: P passed, F failed".
"""
import csv
import json
import os
import signal
import struct
import subprocess
import sys
import tempfile
import time
import zlib
from pathlib import Path

BOUND_U_N = 0.0        # N: bit-exact expected
BOUND_ALPHA = 0.0      # -: bit-exact expected
DURATION_S = 2.5
TIMEOUT_S = 1800       # per epac-sil run, wall s: generous for a loaded 2-core machine

results = []


def check(name, ok, detail):
    results.append(bool(ok))
    print(f"  {'ok  ' if ok else 'FAIL'} {name}: {detail}", flush=True)


def run(sil, out, *args):
    proc = subprocess.run([sil, "--paper", "--out", str(out), *map(str, args)],
                          capture_output=True, text=True, timeout=TIMEOUT_S)
    if proc.returncode != 0:
        raise AssertionError(f"epac-sil {' '.join(map(str, args))}: exit {proc.returncode}: "
                             f"{proc.stderr.strip()}")
    return json.loads((out / "summary.json").read_text())


def trace_rows(path):
    with open(path, newline="") as fh:
        yield from csv.DictReader(fh)


def compare_traces(a, b):
    """(rows, max |du|, max |d ahat|, columns that differ anywhere)"""
    n = 0
    du = da = 0.0
    differ = set()
    for ra, rb in zip(trace_rows(a), trace_rows(b)):
        n += 1
        du = max(du, abs(float(ra["u"]) - float(rb["u"])))
        da = max(da, abs(float(ra["ahat"]) - float(rb["ahat"])))
        differ |= {k for k in ra if ra[k] != rb[k]}
    return n, du, da, differ


def record(entries, seq=1):
    """A parameter record (firmware/include/epac/epac_pstore.h)."""
    body = struct.pack("<IHHI", 0x53504145, 1, len(entries), seq)
    for pid, value in entries:
        body += struct.pack("<HHf", pid, 0, value)
    return body + struct.pack("<I", zlib.crc32(body))


def scenario_pair(sil, tmp, scenario):
    host, pil = tmp / f"{scenario}-host", tmp / f"{scenario}-pil"
    sh = run(sil, host, "--scenario", scenario, "--duration", DURATION_S)
    sp = run(sil, pil, "--scenario", scenario, "--duration", DURATION_S, "--pil")
    n, du, da, differ = compare_traces(host / "trace.csv", pil / "trace.csv")
    want = int(round(DURATION_S * 1000))
    check(f"{scenario}: PIL = host SIL, trace", n == want and du <= BOUND_U_N
          and da <= BOUND_ALPHA and not differ,
          f"{n} ticks, max|du| {du:g} N (bound {BOUND_U_N:g}), max|d ahat| {da:g} "
          f"(bound {BOUND_ALPHA:g}), columns that differ: {sorted(differ) or 'none'}")
    same_log = (host / "bus.log").read_bytes() == (pil / "bus.log").read_bytes()
    lines = sum(1 for _ in open(pil / "bus.log"))
    check(f"{scenario}: PIL = host SIL, bus.log", same_log and lines > 0,
          f"{lines} frames, {'identical' if same_log else 'DIFFERENT'}")
    pil_block = sp.pop("pil", None)
    check(f"{scenario}: PIL = host SIL, summary.json", sp == sh and pil_block is not None
          and pil_block["tick_resends"] == 0 and pil_block["frames_dropped"] == 0,
          f"identical but for the pil block {pil_block}; outcome {sp['outcome']['status']}, "
          f"rms |e| {sp['metrics']['rms_err_m_per_s']:.6f} m/s")


def store_checks(sil, tmp):
    store = tmp / "k50.rec"
    store.write_bytes(record([(11, 50.0)], seq=4))          # k = 50
    host, pil = tmp / "store-host", tmp / "store-pil"
    sh = run(sil, host, "--scenario", "sine:1:5", "--duration", 0.3, "--param-store", store)
    sp = run(sil, pil, "--scenario", "sine:1:5", "--duration", 0.3, "--param-store", store, "--pil")
    n, du, da, differ = compare_traces(host / "trace.csv", pil / "trace.csv")
    ok = (sp["params"]["k"] == 50 and sp["param_store"]["boot"] == "Ok"
          and sp["param_store"]["boot_seq"] == 4 and not differ and n == 300
          and sp["param_store"] == sh["param_store"])
    check("the MCU's drive loads the store at start", ok,
          f"k {sp['params']['k']}, boot {sp['param_store']['boot']} record "
          f"{sp['param_store']['boot_seq']}; {n} ticks identical to the host's: {not differ}")
    bad = bytearray(record([(11, 50.0)]))
    bad[13] ^= 0x01
    store.write_bytes(bytes(bad))
    sp = run(sil, tmp / "bad-pil", "--scenario", "sine:1:5", "--duration", 0.2,
             "--param-store", store, "--pil")
    check("a damaged record on the MCU: defaults, reported", sp["params"]["k"] == 100
          and sp["param_store"]["boot"] == "Corrupt" and sp["param_store"]["store_bad_end"],
          f"k {sp['params']['k']}, boot {sp['param_store']['boot']}, "
          f"store_bad {sp['param_store']['store_bad_end']}")


def live_save(sil, tmp):
    import can
    import cantools
    dbc = cantools.database.load_file(str(Path(__file__).resolve().parents[2] / "firmware"
                                          / "protocol" / "epac.dbc"))
    node = 2
    store = tmp / "saved.rec"
    out = tmp / "live-pil"
    proc = subprocess.Popen([sil, "--live", "--pil", "--paper", "--bus", "socketcand:0", "--node",
                             str(node), "--rtf", "0.02", "--timeout", str(TIMEOUT_S),
                             "--param-store", str(store), "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    saved = None
    try:
        line = proc.stdout.readline()
        if "live on socketcand:0" not in line:
            raise AssertionError(line + proc.stderr.read())
        port = int(line.split(" port ")[1].split()[0])

        def send(bus, name, **sig):
            m = dbc.get_message_by_name(name)
            bus.send(can.Message(arbitration_id=(node << 5) | (m.frame_id & 0x1F),
                                 is_extended_id=False, data=m.encode(sig) if m.length else b""))

        def wait(bus, name):
            m = dbc.get_message_by_name(name)
            want = (node << 5) | (m.frame_id & 0x1F)
            deadline = time.monotonic() + 300
            while time.monotonic() < deadline:
                r = bus.recv(timeout=1.0)
                if r is not None and r.arbitration_id == want:
                    return m.decode(r.data, decode_choices=False)
            raise AssertionError(f"no {name} from the PIL drive within 300 s")

        with can.Bus(interface="socketcand", host="127.0.0.1", port=port, channel="can0") as bus:
            send(bus, "ParamWrite", ParamId=11, Value=50.0)
            wr = wait(bus, "ParamResponse")
            send(bus, "ParamSave")
            saved = wait(bus, "ParamStoreResponse")
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=300)
    ok = (proc.returncode == 0 and wr["Status"] == 0 and saved is not None
          and (saved["Op"], saved["Status"], saved["Count"], saved["Seq"]) == (0, 0, 41, 1)
          and store.exists())
    check("ParamSave on the MCU reaches the store's file", ok,
          f"ParamWrite k=50 {wr['Status'] if ok else '?'}, ParamStoreResponse {saved}, "
          f"file {store.stat().st_size if store.exists() else 'missing'} bytes")
    if ok:
        s = run(sil, tmp / "after-save", "--scenario", "sine:1:5", "--duration", 0.1,
                "--param-store", store)
        check("... and the host SIL loads it", s["params"]["k"] == 50
              and s["param_store"]["boot"] == "Ok", f"k {s['params']['k']}")


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    sil = sys.argv[1]
    tmp = Path(tempfile.mkdtemp(prefix="epac-pil-vs-sil-"))
    for scenario in ("sine", "square"):
        try:
            scenario_pair(sil, tmp, scenario)
        except (AssertionError, subprocess.TimeoutExpired, OSError) as e:
            check(f"{scenario}: PIL run", False, str(e))
    for part in (store_checks, live_save):
        try:
            part(sil, tmp)
        except (AssertionError, subprocess.TimeoutExpired, OSError, KeyError) as e:
            check(part.__name__, False, str(e))
    passed = sum(results)
    print(f"pil-vs-sil: {passed} passed, {len(results) - passed} failed")
    return 0 if passed == len(results) else 1


if __name__ == "__main__":
    sys.exit(main())
