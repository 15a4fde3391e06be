"""The C codec that the firmware uses (generated from the DBC by cantools at
build time, build/gen/epac_can.c) against cantools' own Python codec, byte
for byte, both ways, on random values:

- C packs random raw signal values -> the bytes equal cantools' encode;
- cantools encodes random values / random payloads -> C unpacks the same
  raw values (floats compared bit for bit);
- the physical encode helpers (scale, rounding) agree with cantools.

The C side is a small program that this test writes from the DBC (one pack
and unpack call per message), compiles against the generated codec and
feeds through stdin."""
import random
import struct
import subprocess
from pathlib import Path

import cantools
import pytest
from cantools.database.can.c_source import camel_to_snake_case

ROOT = Path(__file__).resolve().parents[2]
DBC_PATH = ROOT / "firmware" / "protocol" / "epac.dbc"
GEN = ROOT / "build" / "gen"
DB = cantools.database.load_file(str(DBC_PATH))
N_RANDOM = 300          # random vectors per message and direction


def c_type(sig):
    if sig.is_float:
        return "float" if sig.length == 32 else "double"
    bits = 8 if sig.length <= 8 else 16 if sig.length <= 16 else 32 if sig.length <= 32 else 64
    return f"{'int' if sig.is_signed else 'uint'}{bits}_t"


def glue_source():
    """C program: lines 'P <msg> v1 v2 ...' -> packed hex; 'U <msg> <hex>' ->
    raw values ('%a' for floats, so that nothing is lost)."""
    out = ['#include <stdio.h>', '#include <stdlib.h>', '#include <string.h>',
           '#include "epac_can.h"', '', 'int main(void)', '{', '    char name[64];',
           '    char op[4];',
           '    while (scanf("%3s %63s", op, name) == 2) {',
           '        uint8_t buf[8] = {0};']
    for msg in DB.messages:
        snake = camel_to_snake_case(msg.name)
        out.append(f'        if (strcmp(name, "{msg.name}") == 0) {{')
        out.append(f'            struct epac_can_{snake}_t m;')
        out.append('            memset(&m, 0, sizeof(m));')
        out.append('            if (op[0] == \'P\') {')
        for sig in msg.signals:
            f = camel_to_snake_case(sig.name)
            if sig.is_float:
                out.append(f'                {{ double v; if (scanf("%la", &v) != 1) return 2; m.{f} = ({c_type(sig)})v; }}')
            else:
                out.append(f'                {{ long long v; if (scanf("%lld", &v) != 1) return 2; m.{f} = ({c_type(sig)})v; }}')
        out.append(f'                int n = epac_can_{snake}_pack(buf, &m, sizeof(buf));')
        out.append('                if (n < 0) return 3;')
        out.append('                for (int i = 0; i < n; i++) printf("%02x", buf[i]);')
        out.append('                printf("\\n");')
        out.append('            } else {')
        out.append('                char hex[17] = {0};')
        out.append(f'                if ({msg.length} > 0 && scanf("%16s", hex) != 1) return 2;')
        out.append(f'                for (int i = 0; i < {msg.length}; i++) {{ unsigned b; sscanf(hex + 2 * i, "%2x", &b); buf[i] = (uint8_t)b; }}')
        out.append(f'                if (epac_can_{snake}_unpack(&m, buf, {msg.length}) != 0) return 4;')
        for sig in msg.signals:
            f = camel_to_snake_case(sig.name)
            if sig.is_float:
                out.append(f'                printf("%a ", (double)m.{f});')
            else:
                out.append(f'                printf("%lld ", (long long)m.{f});')
        out.append('                printf("\\n");')
        out.append('            }')
        out.append('            fflush(stdout);')
        out.append('            continue;')
        out.append('        }')
    out += ['        return 5;', '    }', '    return 0;', '}']
    return "\n".join(out) + "\n"


@pytest.fixture(scope="module")
def codec_prog(tmp_path_factory):
    if not (GEN / "epac_can.c").exists():
        pytest.fail("build/gen/epac_can.c missing: run make (make test does)")
    d = tmp_path_factory.mktemp("codec")
    (d / "glue.c").write_text(glue_source())
    exe = d / "glue"
    subprocess.run(["cc", "-std=c11", "-O1", "-Wall", "-Werror", f"-I{GEN}",
                    str(d / "glue.c"), str(GEN / "epac_can.c"), "-lm", "-o", str(exe)],
                   check=True)
    return exe


def run_prog(exe, lines):
    proc = subprocess.run([str(exe)], input="\n".join(lines) + "\n", capture_output=True,
                          text=True, check=True)
    return proc.stdout.splitlines()


def random_raw(sig, rng):
    """A random raw value of the signal's wire type."""
    if sig.is_float:
        while True:   # any finite float32 bit pattern
            v = struct.unpack("<f", rng.getrandbits(32).to_bytes(4, "little"))[0]
            if v == v and abs(v) != float("inf"):
                return v
    if sig.is_signed:
        return rng.randint(-(1 << (sig.length - 1)), (1 << (sig.length - 1)) - 1)
    return rng.randint(0, (1 << sig.length) - 1)


def fbits(v):
    return struct.pack("<f", v)


def test_c_pack_equals_cantools_encode(codec_prog):
    rng = random.Random(20261215)
    lines, expected = [], []
    for msg in DB.messages:
        for _ in range(N_RANDOM):
            raw = {s.name: random_raw(s, rng) for s in msg.signals}
            vals = " ".join(float.hex(raw[s.name]) if s.is_float else str(raw[s.name])
                            for s in msg.signals)
            lines.append(f"P {msg.name} {vals}")
            expected.append(msg.encode(raw, scaling=False, strict=False).hex())
    got = run_prog(codec_prog, lines)
    assert len(got) == len(expected)
    mismatches = [(l, g, e) for l, g, e in zip(lines, got, expected) if g != e]
    assert not mismatches, mismatches[:5]
    assert len(expected) == N_RANDOM * len(DB.messages)


def test_cantools_bytes_unpack_identically_in_c(codec_prog):
    rng = random.Random(7)
    lines, frames = [], []
    for msg in DB.messages:
        for k in range(N_RANDOM):
            if k % 2:   # random payloads: every bit pattern
                data = bytes(rng.getrandbits(8) for _ in range(msg.length))
            else:       # cantools-encoded random values
                raw = {s.name: random_raw(s, rng) for s in msg.signals}
                data = msg.encode(raw, scaling=False, strict=False)
            lines.append(f"U {msg.name} {data.hex()}")
            frames.append((msg, data))
    got = run_prog(codec_prog, lines)
    assert len(got) == len(frames)
    for (msg, data), line in zip(frames, got):
        want = msg.decode(data, scaling=False, decode_choices=False)
        fields = line.split()
        assert len(fields) == len(msg.signals)
        for sig, text in zip(msg.signals, fields):
            if sig.is_float:
                c_val = float.fromhex(text)
                py_val = want[sig.name]
                if py_val != py_val:      # NaN payloads: compare the bits
                    assert c_val != c_val, (msg.name, sig.name, data.hex())
                else:
                    assert fbits(c_val) == fbits(py_val), (msg.name, sig.name, data.hex())
            else:
                assert int(text) == want[sig.name], (msg.name, sig.name, data.hex())


N_SCALED = 200   # physical values per scaled signal


def test_scaled_encode_rounding_matches_cantools(tmp_path):
    """Physical -> raw for the scaled telemetry signals: the C helpers
    (generated with --use-float --use-round) round like cantools' encoder,
    except that float32 arithmetic (a 24-bit significand) can land one raw
    step (1e-5 m/s for Vd) off when |raw| nears 2^22..2^23: never more."""
    rng = random.Random(3)
    cases = [("TelemetryA", "Vd"), ("TelemetryB", "AlphaHat"), ("TelemetryC", "Eo")]
    src = ['#include <stdio.h>', '#include "epac_can.h"', 'int main(void) {', '  double v;',
           '  int k;', '  while (scanf("%d %la", &k, &v) == 2) {']
    for i, (m, s) in enumerate(cases):
        snake_m, snake_s = camel_to_snake_case(m), camel_to_snake_case(s)
        src.append(f'    if (k == {i}) printf("%ld\\n", (long)epac_can_{snake_m}_{snake_s}_encode((float)v));')
    src.append('  }')
    src.append('  return 0; }')
    values = []   # (message, signal, value, must_be_exact)
    for m, s in cases:
        sig = DB.get_message_by_name(m).get_signal_by_name(s)
        for k in range(N_SCALED):
            if k % 2:
                # |raw| < 2^20 and 0.7 of a step past an integer: float32 still
                # resolves 1/8 step there, so rounding (not truncation) must
                # give exactly cantools' raw + 1
                r = rng.randint(-(1 << 20) + 1, (1 << 20) - 2)
                v = (r + 0.7) * sig.scale
                exact = True
            else:
                v = rng.uniform(sig.minimum, sig.maximum)
                exact = False
            v = struct.unpack("<f", struct.pack("<f", v))[0]
            values.append((m, s, v, exact))
    (tmp_path / "enc.c").write_text("\n".join(src) + "\n")
    exe = tmp_path / "enc"
    subprocess.run(["cc", "-std=c11", f"-I{GEN}", str(tmp_path / "enc.c"),
                    str(GEN / "epac_can.c"), "-lm", "-o", str(exe)], check=True)
    index = {c: i for i, c in enumerate(cases)}
    feed = "\n".join(f"{index[(m, s)]} {float.hex(v)}" for m, s, v, _ in values)
    got = subprocess.run([str(exe)], input=feed, capture_output=True, text=True,
                         check=True).stdout.split()
    assert len(got) == len(values)
    identical = 0
    for (m, s, v, must), g in zip(values, got):
        msg = DB.get_message_by_name(m)
        others = {x.name: 0 for x in msg.signals if x.name != s}
        raw = msg.decode(msg.encode({**others, s: v}), scaling=False)[s]
        if must:
            assert int(g) == raw, (m, s, v, g, raw)
        assert abs(int(g) - raw) <= 1, (m, s, v, g, raw)
        identical += int(g) == raw
    print(f"scaled encode: {identical}/{len(values)} identical to cantools, "
          "the rest one raw step off (float32 at |raw| > 2^20)")


# ---------------------------------------------------------------------------
# the DBC for the whole bus (epac-log dbc) and the numpy batch decoder

EPAC_LOG = ROOT / ".venv" / "bin" / "epac-log"


def test_bus_dbc_decodes_node_2_with_cantools(tmp_path):
    bus = tmp_path / "bus.dbc"
    proc = subprocess.run([str(EPAC_LOG), "dbc", "--nodes", "1,2", "-o", str(bus)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    db2 = cantools.database.load_file(str(bus))
    per_node = [m for m in DB.messages if m.frame_id >> 5 == 1]
    assert len(db2.messages) == 2 * len(per_node) + 1          # + CommandBroadcast
    for node in (1, 2):
        for m in per_node:
            copy = db2.get_message_by_frame_id(node << 5 | (m.frame_id & 0x1F))
            assert copy.name == f"{m.name}_N{node}"
            assert [(s.name, s.start, s.length, s.is_signed, s.is_float, s.scale, s.offset,
                     s.unit, s.choices) for s in copy.signals] == \
                [(s.name, s.start, s.length, s.is_signed, s.is_float, s.scale, s.offset,
                  s.unit, s.choices) for s in m.signals]
            assert copy.cycle_time == m.cycle_time
            payload = bytes(random.Random(node).randrange(256) for _ in range(m.length))
            assert copy.decode(payload, decode_choices=False) == \
                m.decode(payload, decode_choices=False)
    # cantools' own command line on candump output of node 2 (and node 3,
    # which is not in it)
    hb = DB.get_message_by_name("Heartbeat").encode({
        "State": 1, "FaultCode": 0, "FlagRxRejected": 0, "FlagTxOverflow": 0,
        "FlagSaturated": 0, "FlagAdaptFrozen": 0, "FlagWatchdogOn": 1,
        "FlagParamRefused": 0, "FlagPortAlarm": 0,
        "FlagParamStoreBad": 0, "Counter": 5, "RxErrorCount": 0, "TxOverflowCount": 0})
    tel = DB.get_message_by_name("TelemetryA").encode({"Seq": 7, "V": 1.0, "Vd": 0.1})
    lines = "".join(f"  vcan0  {fid:03X}   [{len(d)}]  {' '.join(f'{b:02X}' for b in d)}\n"
                    for fid, d in ((0x042, hb), (0x048, tel), (0x7E0, b"\x04"), (0x062, hb)))
    out = subprocess.run([str(ROOT / ".venv" / "bin" / "python"), "-m", "cantools", "decode",
                          str(bus)], input=lines, capture_output=True, text=True, check=True)
    text = out.stdout
    assert "Heartbeat_N2(" in text and "State: OperationEnabled" in text
    assert "TelemetryA_N2(" in text and "V: 1.0 m/s" in text and "Seq: 7" in text
    assert "CommandBroadcast(" in text and "Command: EmergencyStop" in text
    assert "Unknown frame id 98 (0x62)" in text               # node 3: not in this DBC
    every = subprocess.run([str(EPAC_LOG), "dbc", "--nodes", "all", "-o", "-"],
                           capture_output=True, text=True, check=True).stdout
    assert len(cantools.database.load_string(every, "dbc").messages) == 62 * len(per_node) + 1
    for bad in ("0", "63", "2-1", "x", ""):
        proc = subprocess.run([str(EPAC_LOG), "dbc", "--nodes", bad, "-o", "-"],
                              capture_output=True, text=True)
        assert proc.returncode == 2 and "--nodes" in proc.stderr, bad


def test_batch_decoder_equals_cantools_on_random_payloads():
    import numpy as np
    from epac_tools.protocol import decode_arrays
    rng = np.random.default_rng(5)
    for m in DB.messages:
        data = rng.integers(0, 256, size=(N_RANDOM, 8), dtype=np.uint8)
        data[:20] = 0
        data[20:40] = 255
        got = decode_arrays(m, data)
        for i in range(N_RANDOM):
            ref = m.decode(bytes(data[i, :m.length]), decode_choices=False)
            for name, value in ref.items():
                g = got[name][i]
                assert g == value or (value != value and g != g), (m.name, name, i, g, value)


def test_set_force_is_the_frame_the_firmware_takes():
    """SetForce (cmd 17): the master's frame of two float32s, Force [N] and
    ForceRate [N/s] (the drive ramps its set-point to Force at that rate),
    DLC 8, the ranges the firmware checks (epac_can_limits.h) +-1e6 N and
    0 to 1e8 N/s; the random round trips above cover it with every other
    message."""
    m = DB.get_message_by_name("SetForce")
    assert m.frame_id == 0x20 | 17 and m.length == 8 and m.senders == ["Master"]
    force, rate = m.signals
    assert (force.name, force.start, force.length, force.is_float, force.unit) == \
        ("Force", 0, 32, True, "N")
    assert (rate.name, rate.start, rate.length, rate.is_float, rate.unit) == \
        ("ForceRate", 32, 32, True, "N/s")
    assert (force.minimum, force.maximum) == (-1e6, 1e6)
    assert (rate.minimum, rate.maximum) == (0, 1e8)
    assert m.decode(m.encode({"Force": -12.5, "ForceRate": 250.0})) == \
        {"Force": -12.5, "ForceRate": 250.0}
    limits = (GEN / "epac_can_limits.h").read_text()
    assert "#define EPAC_CAN_SET_FORCE_FORCE_RATE_MAX (100000000.0f)" in limits
    assert "#define EPAC_CAN_SET_FORCE_FORCE_MAX (1000000.0f)" in limits
