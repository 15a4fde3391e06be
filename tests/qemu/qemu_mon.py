"""qemu_mon.py - run an image under qemu-system-arm and read its memory
through the human monitor on a unix socket (for tests/qemu/*)."""
import os
import re
import socket
import subprocess
import tempfile
import time


def symbols(elf, nm="arm-none-eabi-nm"):
    out = {}
    for line in subprocess.run([nm, elf], check=True, capture_output=True, text=True).stdout.splitlines():
        parts = line.split()
        if len(parts) == 3:
            out[parts[2]] = int(parts[0], 16)
    return out


class Qemu:
    """qemu-system-arm -M MACHINE -kernel ELF with a monitor socket."""

    def __init__(self, machine, elf, extra=(), timeout_s=60.0):
        self.dir = tempfile.mkdtemp(prefix="epac-qemu-")
        self.sock_path = os.path.join(self.dir, "mon.sock")
        cmd = ["qemu-system-arm", "-M", machine, "-nographic", "-serial", "none",
               "-monitor", f"unix:{self.sock_path},server=on,wait=off", "-kernel", elf, *extra]
        self.proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT)
        deadline = time.monotonic() + timeout_s
        self.sock = None
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError("qemu exited: " + self.proc.stdout.read().decode(errors="replace"))
            try:
                s = socket.socket(socket.AF_UNIX)
                s.connect(self.sock_path)
                self.sock = s
                break
            except OSError:
                time.sleep(0.1)
        if self.sock is None:
            self.close()
            raise RuntimeError("no monitor socket from qemu")
        self.sock.settimeout(timeout_s)
        self._read_prompt()

    def _read_prompt(self):
        buf = b""
        while not buf.endswith(b"(qemu) "):
            chunk = self.sock.recv(65536)
            if not chunk:
                raise RuntimeError("monitor closed")
            buf += chunk
        return buf.decode(errors="replace")

    def cmd(self, text):
        self.sock.sendall((text + "\n").encode())
        return self._read_prompt()

    def words(self, addr, n=1):
        out = self.cmd(f"xp /{n}wx 0x{addr:x}")
        vals = []
        for line in out.splitlines():
            m = re.match(r"^[0-9a-f]{16}:((?: 0x[0-9a-f]{8})+)", line.strip())
            if m:
                vals += [int(v, 16) for v in m.group(1).split()]
        if len(vals) < n:
            raise RuntimeError(f"monitor read of 0x{addr:x} failed: {out!r}")
        return vals[:n]

    def byte(self, addr):
        """one byte (enums are one byte under the ARM EABI's short enums)"""
        word = self.words(addr & ~3)[0]
        return (word >> (8 * (addr & 3))) & 0xFF

    def close(self):
        try:
            if self.sock is not None:
                self.sock.sendall(b"quit\n")
        except OSError:
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
