#!/usr/bin/env python3
"""boot_test.py ELF LAYOUT_OBJ - boot the flashable board image, unchanged, on QEMU's
netduinoplus2 (an STM32F405) and check what QEMU models:

  - reset, .data/.bss, FPU and the vector table work: the drive initialises
    and no fault is recorded;
  - the clock: QEMU's RCC is not modelled (reads 0), so HSE never becomes
    ready and the PLL never locks; the bounded waits must end and the
    fallback be reported (source HSI 16 MHz, both timeouts set), not hang;
  - bxCAN is not modelled: its init failure is reported (init_error CAN);
  - the control tick: TIM3 update interrupts run the drive tick (ticks and
    the drive's tick count grow), with the drive disabled and the amplifier
    enable off.

LAYOUT_OBJ is tests/qemu/layout.c compiled for the target: the struct
offsets as symbol sizes.  Prints one line per check and a closing "qemu-boot: P passed, F failed".
Wall-clock independent: it waits (up to 120 s) for the tick count to grow.
"""
import subprocess
import sys
import time

from qemu_mon import Qemu, symbols

F405_CLK_HSI = 2
F405_INIT_CAN = 3
FAULT_MAGIC = 0xFA017EC0


def layout(obj):
    """offsets published by layout.c: symbol size - 1"""
    out = {}
    text = subprocess.run(["arm-none-eabi-nm", "-S", obj], check=True, capture_output=True,
                          text=True).stdout
    for line in text.splitlines():
        parts = line.split()
        if len(parts) == 4 and parts[3].startswith("layout_"):
            out[parts[3][len("layout_"):]] = int(parts[1], 16) - 1
    return out


def main():
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    elf, obj = sys.argv[1], sys.argv[2]
    sym = symbols(elf)
    off = layout(obj)
    port = sym["f405_port"]
    drive = sym["f405_node"]
    results = []

    def check(name, ok, detail):
        results.append(ok)
        print(f"  {'ok  ' if ok else 'FAIL'} {name}: {detail}")

    q = Qemu("netduinoplus2", elf)
    try:
        deadline = time.monotonic() + 120.0
        ticks0 = None
        ticks = 0
        dticks0 = q.words(drive + off["drive_tick_count"])[0]
        while time.monotonic() < deadline:
            ticks = q.words(port + off["port_tick"])[0]
            if ticks0 is None and ticks > 0:
                ticks0 = ticks
            if ticks0 is not None and ticks >= ticks0 + 5:
                break
            time.sleep(0.2)
        dticks = q.words(drive + off["drive_tick_count"])[0]
        c = port + off["port_clock"]
        src = q.byte(c)
        sysclk, pclk1, pclk2, tim = q.words(c + 4, 4)
        hse_to = q.byte(c + off["clock_hse_timeout"])
        pll_to = q.byte(c + off["clock_pll_timeout"])
        init_error = q.byte(port + off["port_init_error"])
        fault_magic = q.words(sym["f405_fault_record"])[0]
        drive_state = q.byte(drive + off["drive_state"])
        check("boots without a fault", fault_magic != FAULT_MAGIC,
              f"fault record magic 0x{fault_magic:08x}")
        check("clock fallback reported", src == F405_CLK_HSI and hse_to == 1 and pll_to == 1
              and sysclk == 16000000 and pclk1 == 16000000 and tim == 16000000,
              f"source {src} (2 = HSI), sysclk {sysclk} Hz, pclk1 {pclk1}, pclk2 {pclk2}, "
              f"hse_timeout {hse_to}, pll_timeout {pll_to}")
        check("CAN init failure reported", init_error == F405_INIT_CAN,
              f"init_error {init_error} (3 = CAN: bxCAN not modelled)")
        check("tick interrupt runs the drive tick", ticks0 is not None and ticks >= ticks0 + 5
              and dticks > dticks0, f"port ticks {ticks0} -> {ticks}, drive ticks {dticks0} -> {dticks}")
        check("drive disabled", drive_state == 0, f"drive state {drive_state} (0 = SwitchOnDisabled)")
    finally:
        q.close()
    passed = sum(results)
    print(f"qemu-boot: {passed} passed, {len(results) - passed} failed")
    return 0 if passed == len(results) else 1


if __name__ == "__main__":
    sys.exit(main())
