"""pil_client.py - the host end of the PIL link (hal/pil/epac_pil_link.h),
written again in Python: the tests hold the C framing on the MCU against
this independent implementation.  Starts the PIL image under
qemu-system-arm -M netduinoplus2 with USART1 on a unix socket."""
import os
import socket
import struct
import subprocess
import tempfile
import time
import zlib

SOF = 0xA5
LINK_PROTO = 4   # EPAC_PIL_PROTO: the TICK carries the count
HELLO, TICK, REPLY, QUIT, INJECT, FAULT, NAK = 0x80, 0x01, 0x81, 0x02, 0x03, 0x83, 0x8F
STORE, SETUP, READY, STATUS = 0x04, 0x05, 0x84, 0x85
PSTORE_MAGIC = 0x53504145


def crc16(data, crc=0xFFFF):
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if crc & 0x8000 else (crc << 1)
            crc &= 0xFFFF
    return crc


def frame(ftype, payload=b""):
    """0xA5, type, length (u16 little-endian, link protocol 4), payload, CRC"""
    body = struct.pack("<BH", ftype, len(payload)) + payload
    return bytes([SOF]) + body + struct.pack("<H", crc16(body))


def f32_bits(x):
    return struct.unpack("<I", struct.pack("<f", x))[0]


def bits_f32(b):
    return struct.unpack("<f", struct.pack("<I", b))[0]


def record(entries, seq=0):
    """A parameter record (firmware/include/epac/epac_pstore.h) of
    [(param id, value)]: zlib's CRC-32 is the record's IEEE 802.3 CRC."""
    body = struct.pack("<IHHI", PSTORE_MAGIC, 1, len(entries), seq)
    for pid, value in entries:
        body += struct.pack("<HHf", pid, 0, value)
    return body + struct.pack("<I", zlib.crc32(body))


def can_bytes(fid, data, flags=0):
    return struct.pack("<IBB", fid, len(data), flags) + bytes(data).ljust(8, b"\0")


def parse_reply(p):
    seq, status, state, fault, amp = struct.unpack_from("<IBBBB", p, 0)
    u, v, zhat, vhat, ahat = struct.unpack_from("<IIIII", p, 8)
    instr, n_tx = struct.unpack_from("<IB", p, 28)
    tx = []
    for i in range(n_tx):
        fid, dlc, flags = struct.unpack_from("<IBB", p, 33 + 14 * i)
        tx.append((fid, dlc, flags, bytes(p[33 + 14 * i + 6:33 + 14 * i + 14])))
    return dict(seq=seq, status=status, state=state, fault=fault, amp=amp, u=u, v=v,
                zhat=zhat, vhat=vhat, ahat=ahat, instr=instr, tx=tx)


class Pil:
    def __init__(self, elf, icount=False, log=None, timeout_s=120.0):
        self.dir = tempfile.mkdtemp(prefix="epac-pil-")
        path = os.path.join(self.dir, "usart1.sock")
        cmd = ["qemu-system-arm", "-M", "netduinoplus2", "-nographic", "-monitor", "none",
               "-chardev", f"socket,id=pil,path={path},server=on,wait=on",
               "-serial", "chardev:pil", "-semihosting-config", "enable=on,target=native",
               "-kernel", elf]
        if icount:
            cmd += ["-icount", "shift=0"]
        if log:
            cmd += ["-d", "unimp", "-D", log]
        self.proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT)
        self.timeout_s = timeout_s
        deadline = time.monotonic() + timeout_s
        self.sock = None
        while time.monotonic() < deadline and self.sock is None:
            if self.proc.poll() is not None:
                raise RuntimeError("qemu exited: " + self.proc.stdout.read().decode(errors="replace"))
            try:
                s = socket.socket(socket.AF_UNIX)
                s.connect(path)
                self.sock = s
            except OSError:
                time.sleep(0.05)
        if self.sock is None:
            raise RuntimeError("qemu's USART socket did not appear")
        self.sock.settimeout(timeout_s)
        self.buf = b""

    def send(self, ftype, payload=b"", corrupt=False):
        f = bytearray(frame(ftype, payload))
        if corrupt:
            f[-3] ^= 0x40
        self.sock.sendall(bytes(f))

    def recv(self):
        """the next well-formed frame: (type, payload)"""
        while True:
            while len(self.buf) < 4 or len(self.buf) < 6 + self._length():
                chunk = self.sock.recv(4096)
                if not chunk:
                    raise RuntimeError("PIL link closed")
                self.buf += chunk
                while self.buf and self.buf[0] != SOF:
                    self.buf = self.buf[1:]
            n = self._length()
            body, crc = self.buf[1:4 + n], struct.unpack("<H", self.buf[4 + n:6 + n])[0]
            self.buf = self.buf[6 + n:]
            if crc16(body) == crc:
                return body[0], body[3:]

    def _length(self):
        """the payload length of the frame at the head of buf (u16 LE)"""
        return self.buf[2] | (self.buf[3] << 8)

    def setup(self, entries, force_limit=float("inf")):
        """SETUP: the settings on the firmware's defaults, [(param id,
        value)]; returns READY's (status, bad parameter, boot store result)."""
        self.send(SETUP, struct.pack("<f", force_limit) + record(entries))
        ftype, payload = self.recv()
        if ftype != READY:
            raise RuntimeError(f"expected READY, got type 0x{ftype:02x}")
        return tuple(payload[:3])

    def tick(self, seq, time_us, v=None, count=None, enc_fail=False, rx=(), corrupt=False):
        """One TICK; the REPLY as a dict (its STATUS snapshot's raw bytes under
        "status"), or ("nak", payload)."""
        kind, value = (0, f32_bits(v)) if count is None else (1, count & 0xFFFFFFFF)
        count_kind = 0 if count is None else 1   # the position's count: with counts only
        p = struct.pack("<IIBBIBIB", seq, time_us, kind, 1 if enc_fail else 0, value,
                        count_kind, value if count_kind else 0, len(rx))
        p += b"".join(can_bytes(*f) for f in rx)
        self.send(TICK, p, corrupt=corrupt)
        status = None
        while True:
            ftype, payload = self.recv()
            if ftype == NAK:
                return ("nak", payload)
            if ftype == STATUS:
                status = payload
                continue
            if ftype != REPLY:
                raise RuntimeError(f"expected STATUS/REPLY, got type 0x{ftype:02x}")
            r = parse_reply(payload)
            if status is None or struct.unpack_from("<I", status, 0)[0] != r["seq"]:
                raise RuntimeError(f"REPLY of tick {r['seq']} without its STATUS")
            r["status_bytes"] = status[4:]
            return r

    def close(self):
        try:
            self.send(QUIT)
        except OSError:
            pass
        try:
            rc = self.proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            rc = self.proc.wait()
        return rc
