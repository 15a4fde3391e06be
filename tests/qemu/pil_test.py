#!/usr/bin/env python3
"""pil_test.py PIL_ELF REPLAY_BIN - the PIL image on QEMU's netduinoplus2,
in lock step with a plant here, over the emulated USART.

  1. link: HELLO; the clock fallback the image reports (QEMU has no RCC);
     SETUP with the paper's idealised drive (force_max = 0, v_max = 0, set
     explicitly: a flashed drive's defaults limit it to 500 N and 2 m/s),
     READY.
  2. closed loop, 2 s of the paper's sine (v_d = 10 sin 10t, a SetVelocity
     frame every tick) against a 10 kg mass with viscous and Coulomb
     friction: the drive enables, tracks, sends heartbeats and telemetry.
  3. the same inputs through the host build of the firmware (REPLAY_BIN):
     force, ẑ, v̂, α̂, state and every CAN frame bit for bit.
  4. a corrupted TICK gets a NAK and its resend goes on; a repeated TICK is
     answered again without running the tick twice.
  5. encoder counts: the board's counts -> velocity code on the MCU; the
     encoder then stops counting while the amplifier pushes: sensor fault
     within the 5-period rule (plus the one tolerated reversal period),
     0 N, amplifier enable off.
  6. faults: a stack overflow, a bus fault and a failed assertion each end
     in the fault entry, which drops the force first (its GPIOB_BSRR and
     DAC_DHR12R1 stores appear in QEMU's log) and reports it (FAULT frame:
     0 N, amplifier off).
Prints one line per check and "qemu-pil: P passed, F failed".
"""
import math
import os
import struct
import subprocess
import sys
import tempfile

from pil_client import FAULT, HELLO, INJECT, LINK_PROTO, Pil, bits_f32, f32_bits

# the paper's idealised drive: force_max = 0, v_max = 0, a_max = 0, stop_cat = 0
PAPER = [(16, 0.0), (19, 0.0), (36, 0.0), (37, 0.0)]
PAPER_ARGS = ["force_max=0", "v_max=0", "a_max=0", "stop_cat=0"]   # the same for the host twin

M_KG, SIGMA2, FC_N = 10.0, 0.4, 50.0
DT = 1e-3
NODE_CMD, NODE_SETVEL = 0x20, 0x21
RES_M = 1e-6


def f32(x):
    return struct.unpack("<f", struct.pack("<f", x))[0]


class Plant:
    """m v' = u - sigma2 v - f_c tanh(v / 1e-3), 20 Euler substeps per tick."""

    def __init__(self):
        self.v = 0.0
        self.x = 0.0

    def step(self, u):
        h = DT / 20
        for _ in range(20):
            a = (u - SIGMA2 * self.v - FC_N * math.tanh(self.v / 1e-3)) / M_KG
            self.x += self.v * h
            self.v += a * h


def pad8(d):
    return bytes(d).ljust(8, bytes(1)).hex()


def setvel(t):
    vd, vdd = 10.0 * math.sin(10.0 * t), 100.0 * math.cos(10.0 * t)
    return (NODE_SETVEL, struct.pack("<ff", vd, vdd))


def main():
    elf, replay = sys.argv[1], sys.argv[2]
    results = []

    def check(name, ok, detail):
        results.append(bool(ok))
        print(f"  {'ok  ' if ok else 'FAIL'} {name}: {detail}")

    pil = Pil(elf, icount=True)   # as epac-sil --pil runs it: the MCU's clock runs by its instructions
    try:
        ftype, hello = pil.recv()
        check("HELLO", ftype == HELLO and hello[0] == LINK_PROTO and hello[1] == 0,
              f"link protocol {hello[0]}, encoder init status {hello[1]}, clock source "
              f"{hello[2]} (2 = HSI: QEMU's RCC is not modelled, the fallback is reported)")
        ready = pil.setup(PAPER)
        check("SETUP -> READY", ready == (0, 0, 2),
              f"settings status {ready[0]}, bad parameter {ready[1]}, store {ready[2]} "
              f"(2 = no store)")
        plant = Plant()
        lines, replies = [], []
        seq = 0
        ticks = 2000
        errs = []
        hb = tel = 0
        for k in range(ticks):
            seq += 1
            t = k * DT
            rx = [(NODE_CMD, b"\x01")] if k == 0 else []
            rx.append(setvel(t))
            v_meas = f32(plant.v)
            if k == 500:          # a corrupted TICK: NAK, then the resend
                r = pil.tick(seq, k * 1000, v=v_meas, rx=rx, corrupt=True)
                check("corrupted TICK refused", r[0] == "nak", f"answer {r[0] if isinstance(r, tuple) else 'REPLY'}")
            r = pil.tick(seq, k * 1000, v=v_meas, rx=rx)
            if k == 700:          # the same TICK again: same answer, not run twice
                r2 = pil.tick(seq, k * 1000, v=v_meas, rx=rx)
                check("repeated TICK answered, not re-run", r2 == r, "identical STATUS and REPLY")
            lines.append(f"{k * 1000} {f32_bits(v_meas):08x} {len(rx)}" + "".join(
                f" {fid:x} {len(d)} 0 {pad8(d)}" for fid, d in rx))
            replies.append(r)
            hb += sum(1 for f in r["tx"] if f[0] & 0x1F == 2)
            tel += sum(1 for f in r["tx"] if f[0] & 0x1F == 8)
            u = bits_f32(r["u"])
            plant.step(u)
            if t >= 1.0:
                errs.append(plant.v - 10.0 * math.sin(10.0 * (t + DT)))
        rms = math.sqrt(sum(e * e for e in errs) / len(errs))
        enabled = all(r["state"] == 1 for r in replies[1:])
        check("closed loop on the MCU", enabled and rms < 0.5,
              f"{ticks} ticks enabled={enabled}, RMS(v - v_d) over t >= 1 s {rms:.4f} m/s, "
              f"{hb} heartbeats, {tel} telemetry samples")
        check("heartbeat and telemetry", hb == 20 and tel == 200, "every 100 ms and at 100 Hz")
        # the STATUS snapshot (hal/pil/epac_pil_link.c, epac_pil_put_status): watchdog_trips at
        # byte 40, the application's exec_us_max at byte 140
        last = replies[-1]["status_bytes"]
        wd_trips, = struct.unpack_from("<I", last, 40)
        exec_us, = struct.unpack_from("<I", last, 140)
        check("the MCU's clock runs while its tick runs", exec_us >= 1 and wd_trips == 0 and enabled,
              f"longest tick {exec_us} us by the MCU's own clock; Enable and SetVelocity in the "
              f"first tick, no watchdog trip in {ticks} ticks")

        # host twin, bit for bit
        out = subprocess.run([replay, *PAPER_ARGS], input="\n".join(lines) + "\n", capture_output=True,
                             text=True, check=True).stdout.splitlines()
        mism = []
        max_du = max_da = 0.0
        for k, (line, r) in enumerate(zip(out, replies)):
            f = line.split()
            host = (int(f[0]), int(f[1]), int(f[2]), int(f[3], 16), int(f[4], 16),
                    int(f[5], 16), int(f[6], 16))
            mcu = (r["status"], r["state"], r["fault"], r["u"], r["zhat"], r["vhat"], r["ahat"])
            n_tx = int(f[7])
            host_tx = [(int(f[8 + 3 * i], 16), int(f[9 + 3 * i]), f[10 + 3 * i]) for i in range(n_tx)]
            mcu_tx = [(fid, dlc, data.hex()) for fid, dlc, _fl, data in r["tx"]]
            max_du = max(max_du, abs(bits_f32(host[3]) - bits_f32(mcu[3])))
            max_da = max(max_da, abs(bits_f32(host[6]) - bits_f32(mcu[6])))
            if host != mcu or host_tx != mcu_tx:
                mism.append(k)
        check("MCU = host build, bit for bit", len(out) == ticks and not mism,
              f"{ticks} ticks, {len(mism)} differ (first {mism[:3]}), max|du| {max_du:g} N, "
              f"max|d ahat| {max_da:g}")

        # encoder counts through the board's code, then a dead encoder
        base = 123456789
        count = base + int(math.floor(plant.x / RES_M))
        r = pil.tick(seq + 1, ticks * 1000, count=count, rx=[setvel(ticks * DT)])
        seq += 1
        plant.step(bits_f32(r["u"]))
        ok_v = True
        for k in range(ticks + 1, ticks + 50):
            prev = count
            count = base + int(math.floor(plant.x / RES_M))
            seq += 1
            r = pil.tick(seq, k * 1000, count=count, rx=[setvel(k * DT)])
            want = f32(f32(float(count - prev)) * f32(f32(RES_M) / f32(DT)))
            ok_v = ok_v and bits_f32(r["v"]) == want
            plant.step(bits_f32(r["u"]))
        check("velocity from encoder counts", ok_v and r["state"] == 1,
              f"49 ticks: v = dcount x (1e-6 m / 1 ms) in float32 on the MCU, state {r['state']}")
        pushing_at = fault_at = None
        u_after = amp_after = None
        for k in range(ticks + 50, ticks + 80):
            seq += 1
            r = pil.tick(seq, k * 1000, count=count, rx=[(NODE_SETVEL, struct.pack("<ff", 10.0, 0.0))])
            if pushing_at is None and abs(bits_f32(r["u"])) >= 400.0:
                pushing_at = k
            if fault_at is None and r["state"] == 3:
                fault_at, u_after, amp_after = k, bits_f32(r["u"]), r["amp"]
        ok = (pushing_at is not None and fault_at is not None and r["fault"] == 2 and
              fault_at - pushing_at <= 1 + 5 + 1 and u_after == 0.0 and amp_after == 0)
        check("dead encoder while pushing -> sensor fault", ok,
              f"|u| >= 400 N from tick {pushing_at}, Fault(Sensor={r['fault']}) at tick {fault_at}, "
              f"then u {u_after} N, amplifier enable {amp_after}")
    finally:
        rc = pil.close()
    check("QUIT ends the emulation", rc == 0, f"qemu exit status {rc}")

    for kind, name, fkind in ((1, "stack overflow", 0), (2, "bus fault", 0), (3, "assert", 1)):
        log = os.path.join(tempfile.mkdtemp(prefix="epac-pil-"), "unimp.log")
        pil = Pil(elf, log=log)
        try:
            pil.recv()                                  # HELLO
            pil.send(INJECT, bytes([kind]))
            ftype, p = pil.recv()
        finally:
            rc = pil.close()
        with open(log, encoding="utf-8", errors="replace") as fh:
            writes = [l for l in fh if "unimplemented device write" in l and
                      ("GPIOB" in l or "DAC" in l)]
        drops = (len(writes) >= 2 and "GPIOB" in writes[0] and "offset 0x018" in writes[0] and
                 "value 0x10000000" in writes[0] and "DAC" in writes[1] and "offset 0x008" in writes[1])
        ok = ftype == FAULT and p[0] == fkind and struct.unpack_from("<f", p, 5)[0] == 0.0 and p[9] == 0
        ipsr = struct.unpack_from("<I", p, 1)[0] if ftype == FAULT else None
        check(f"{name} drops the force in its handler", ok and drops,
              f"FAULT frame kind {p[0] if ftype == FAULT else '-'} ipsr {ipsr}, u 0 N, enable off; "
              f"first handler stores: {'GPIOB_BSRR enable-off, DAC zero code' if drops else writes[:2]}")
    passed = sum(results)
    print(f"qemu-pil: {passed} passed, {len(results) - passed} failed")
    return 0 if passed == len(results) else 1


if __name__ == "__main__":
    sys.exit(main())
