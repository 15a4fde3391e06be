"""epac-master's bus link: opening the bus, sending, logging, reception and
waiting for an answer.

The bus is python-can's (``can.Bus`` chosen with python-can's own
-i/-c/-b/--bus-kwargs options and config files), reception runs in a
``can.Notifier`` thread, every frame in both directions goes to the log
through python-can's writer. Received frames are decoded with
``protocol.Protocol`` and handed to the handlers (run statistics, monitor).
"""

from __future__ import annotations

import argparse
import collections
import logging
import socket
import struct
import sys
import threading
import time
from typing import Any, Callable

import can
import can.cli

from .errors import EXIT_BUS, BadInput, ToolError
from .protocol import (BROADCAST_NODE, SAMPLE_NAMES, Decoded, Protocol,
                       ProtocolError)

PROG = "epac-master"

#: python-can's socketcand client logs a warning for every TCP read that ends
#: inside a frame ("Got incomplete message => waiting for more data": normal
#: on a stream) and for every failed connect attempt of its 10 s retry loop
#: (hundreds of thousands of lines at full CPU for a wrong port). Neither is
#: news to the user: open_link probes the server itself and says once what
#: is wrong; python-can's errors still show.
SOCKETCAND_LOGGER = "can.interfaces.socketcand.socketcand"


def quiet_socketcand() -> None:
    """Keep python-can's socketcand chatter (its warnings) out of the output."""
    logging.getLogger(SOCKETCAND_LOGGER).setLevel(logging.ERROR)


#: How often a refused connection is tried again while --timeout lasts [s].
CONNECT_RETRY_S = 0.05


def probe_socketcand(host: str, port: int, timeout: float, where: str) -> None:
    """Connect to the socketcand server at host:port and close again, trying
    for up to ``timeout`` s (a server that is still starting refuses
    connections for a moment); ToolError(EXIT_BUS) with one line when no
    connection was made in that time. python-can's own client would retry
    for 10 s whatever --timeout says."""
    deadline = time.monotonic() + timeout
    last: Exception | None = None
    while True:
        left = deadline - time.monotonic()
        try:
            with socket.create_connection((host, port), timeout=max(0.05, left)):
                return
        except OSError as exc:
            last = exc
        if time.monotonic() + CONNECT_RETRY_S >= deadline:
            break
        time.sleep(CONNECT_RETRY_S)
    reason = getattr(last, "strerror", None) or str(last) or type(last).__name__
    raise ToolError(EXIT_BUS, f"cannot open the bus {where}: no socketcand server at "
                              f"{host}:{port} ({reason}, tried for {timeout:g} s; is the "
                              "port right and the server running?)")


#: At shutdown, frames still queued are read (and logged) for this long at
#: most [s]; a bus that delivers more than that is left unread (and said so).
DRAIN_S = 0.5
#: About how many bytes a frame takes on python-can's socketcand TCP stream
#: (< frame 028 1700000000.123456 0102030405060708 >).
SOCKETCAND_FRAME_BYTES = 50


def unread_text(bus: can.BusABC, drained: int, drain_s: float) -> str:
    """What a bounded shutdown left unread, as far as the interface tells:
    python-can's socketcand client keeps parsed frames in a queue and the
    rest in its TCP socket (both counted here when python-can has them);
    other interfaces only say that frames were still coming."""
    text = (f"frames were still arriving after {drain_s:g} s of reading at shutdown "
            f"({drained} read then)")
    parts = []
    queue = getattr(bus, "_SocketCanDaemonBus__message_buffer", None)
    if queue is not None:
        parts.append(f"{len(queue)} frames queued in python-can")
    sock = getattr(bus, "_SocketCanDaemonBus__socket", None)
    if sock is not None:
        try:
            import fcntl
            import termios
            nbytes = struct.unpack("i", fcntl.ioctl(sock.fileno(), termios.FIONREAD,
                                                    b"\0\0\0\0"))[0]
            parts.append(f"{nbytes} bytes in the TCP socket (about "
                         f"{nbytes // SOCKETCAND_FRAME_BYTES} frames)")
        except (OSError, ValueError, ImportError):
            pass
    if parts:
        text += "; left unread: " + ", ".join(parts)
    return text + "; they are not counted and not in the log"


# ---------------------------------------------------------------------------
# The bus link: sending, logging, reception and waiting

class _Receiver(can.Listener):
    """Notifier callback: log, count and decode every received frame."""

    def __init__(self, link: "Link"):
        self.link = link

    def on_message_received(self, msg: can.Message) -> None:
        self.link._received(msg)

    def on_error(self, exc: Exception) -> None:
        self.link._bus_failed(exc)


class Link:
    """A bus, its log, and what has been received on it.

    ``send`` transmits and logs one frame; received frames are logged,
    counted per message name, decoded and passed to the ``handlers`` (in
    the Notifier thread). Heartbeats, ParamResponses and Versions are also
    kept for ``wait_for``.
    """

    def __init__(self, bus: can.BusABC, proto: Protocol, where: str,
                 channel: Any = None, log_path: str | None = None):
        self.bus = bus
        self.proto = proto
        self.where = where                    # "socketcand/can0", for messages
        self.channel = channel
        self.handlers: list[Callable[[Decoded], None]] = []
        self.tx_counts: collections.Counter = collections.Counter()
        self.rx_counts: collections.Counter = collections.Counter()
        self.undecodable = 0
        self.bus_error: Exception | None = None
        self._log_lock = threading.Lock()
        self._cond = threading.Condition()
        self._serial = 0
        self._recent: collections.deque = collections.deque(maxlen=4096)
        self.last_heartbeat: dict[int, Decoded] = {}
        self.writer = None
        self.log_path = log_path
        if log_path:
            try:
                self.writer = can.Logger(log_path)
            except (OSError, ValueError) as exc:
                raise BadInput(f"cannot write log {log_path}: {exc}") from None
        self.count_node: int | None = None   # None: count every node by name
        self.drain_s = DRAIN_S                # shutdown reads the queue this long at most
        self.drained = 0                      # frames read at shutdown
        self.unread: str | None = None        # what shutdown left unread
        self.rx_buffer_bytes: int | None = None   # SocketCAN receive buffer (open_link)
        self._stopped = False
        self._receiver = _Receiver(self)
        self.notifier: can.Notifier | None = None

    def start(self) -> None:
        """Start reception (once). Called by send and wait_for, so handlers
        added before the first of those see every frame: the bus queues
        what arrives before."""
        if self.notifier is None and not self._stopped:
            self.notifier = can.Notifier(self.bus, [self._receiver],
                                         timeout=0.05)

    # -- reception (Notifier thread) -------------------------------------
    def _received(self, msg: can.Message) -> None:
        # Everything the Notifier hands us came from the bus: the bus is never
        # opened with receive_own_messages, so our own frames do not come
        # back (they are logged at send).  python-can's socketcan marks every
        # frame created on this host is_rx = False (MSG_DONTROUTE), which on
        # a vcan includes the drive's: do not trust the flag, set it.
        msg.is_rx = True
        self._log(msg)
        try:
            dec = self.proto.decode(msg)
        except ProtocolError:
            self.undecodable += 1
            self.rx_counts["undecodable"] += 1
            return
        if dec is None:
            self.rx_counts["other ids"] += 1
            return
        if dec.name == "Heartbeat" and not self.proto.valid_heartbeat(dec.signals):
            # a State or FaultCode outside the DBC's tables: random traffic
            # on a heartbeat id, not a drive's heartbeat (never a state)
            self.rx_counts["invalid heartbeats"] += 1
            return
        if self.count_node in (None, BROADCAST_NODE) or \
                dec.node == self.count_node:
            self.rx_counts[dec.name] += 1
        else:
            self.rx_counts["other nodes"] += 1
        for handler in self.handlers:
            handler(dec)
        if dec.name not in SAMPLE_NAMES:
            with self._cond:
                self._serial += 1
                self._recent.append((self._serial, dec))
                if dec.name == "Heartbeat":
                    self.last_heartbeat[dec.node] = dec
                self._cond.notify_all()

    def _bus_failed(self, exc: Exception) -> None:
        with self._cond:
            self.bus_error = exc
            self._cond.notify_all()

    def _log(self, msg: can.Message) -> None:
        if self.writer is not None:
            with self._log_lock:
                self.writer.on_message_received(msg)

    # -- sending (main thread) -------------------------------------------
    def send(self, name: str, node: int,
             signals: dict[str, Any] | None = None) -> can.Message:
        """Encode, send and log one frame. Raises ToolError(EXIT_BUS)."""
        msg = self.proto.encode(name, node, signals)
        self.send_message(msg, name)
        return msg

    def send_message(self, msg: can.Message, name: str) -> None:
        self.start()
        self.check_bus()
        # stamped before it goes: an answer the bus stamps on arrival (a
        # socketcand server's wall clock, a kernel's) can come back before
        # send returns, and must not be logged earlier than its request
        sent_at = time.time()
        try:
            self.bus.send(msg, timeout=0.2)
        except can.CanError as exc:
            raise ToolError(EXIT_BUS, f"cannot send {name} on {self.where}: "
                                      f"{exc}") from None
        except OSError as exc:
            # a socketcand server gone (BrokenPipeError, ConnectionResetError):
            # the bus is lost, which is not a closed stdout
            self.bus_error = self.bus_error or f"connection lost ({exc})"
            raise ToolError(EXIT_BUS, f"cannot send {name} on {self.where}: the bus "
                                      f"connection is lost ({exc})") from None
        msg.timestamp = sent_at
        msg.is_rx = False
        if msg.channel is None and self.channel is not None:
            msg.channel = self.channel
        self.tx_counts[name] += 1
        self._log(msg)

    def check_bus(self) -> None:
        if self.bus_error is not None:
            raise ToolError(EXIT_BUS, f"bus {self.where} failed: "
                                      f"{self.bus_error}")

    # -- waiting -----------------------------------------------------------
    def mark(self) -> int:
        """A point in the reception history; wait_for looks after it."""
        with self._cond:
            return self._serial

    def wait_for(self, pred: Callable[[Decoded], bool], timeout: float,
                 after: int = 0) -> Decoded | None:
        """The first kept frame received after ``after`` that satisfies
        ``pred``, waiting up to ``timeout`` s; None on timeout."""
        self.start()
        deadline = time.monotonic() + timeout
        seen = after
        with self._cond:
            while True:
                for serial, dec in self._recent:
                    if serial > seen:
                        seen = serial
                        if pred(dec):
                            return dec
                if self.bus_error is not None:
                    self.check_bus()
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return None
                self._cond.wait(remaining)

    def stop_reception(self) -> None:
        """Stop the Notifier, then take (log, count, decode) the frames still
        queued in the bus for at most ``drain_s`` seconds: on a bus busier
        than this process can read, shutdown ends in bounded time, and
        ``unread`` says what was left (None when the queue ran dry)."""
        if self._stopped:
            return
        self._stopped = True
        if self.notifier is not None:
            self.notifier.stop(timeout=1.0)
        deadline = time.monotonic() + self.drain_s
        while True:
            if time.monotonic() >= deadline:
                self.unread = unread_text(self.bus, self.drained, self.drain_s)
                break
            try:
                msg = self.bus.recv(0)
            except can.CanError:
                break
            if msg is None:
                break
            self._received(msg)
            self.drained += 1

    def close(self) -> None:
        """Stop reception, close log and bus. What a bounded shutdown left
        unread is said on stderr (once: run reports it in its summary)."""
        try:
            reported = self._stopped
            self.stop_reception()
            if self.unread and not reported:
                print(f"{PROG}: warning: the bus was busier than this master could "
                      f"read: {self.unread}", file=sys.stderr)
        finally:
            if self.writer is not None:
                with self._log_lock:
                    self.writer.stop()
            self.bus.shutdown()


def open_link(args: argparse.Namespace) -> Link:
    """Open the bus and the log as the options say (python-can's rules)."""
    proto = Protocol(getattr(args, "dbc", None))   # BadInput names the DBC
    given = {k: getattr(args, k) for k in ("interface", "channel")
             if k in args}
    try:
        cfg = can.util.load_config(config=given)
    except can.CanInterfaceNotImplementedError as exc:
        raise BadInput(str(exc)) from None
    if not cfg.get("interface"):
        raise BadInput("no CAN interface: give -i/--interface (and -c/"
                       "--channel) or set one in a python-can config file "
                       "or $CAN_INTERFACE")
    where = f"{cfg.get('interface')}/{cfg.get('channel')}"
    # python-can's socketcand client loses its last frames on close unless
    # tcp_tune (TCP_NODELAY, quick ACKs) is on; --bus-kwargs tcp_tune=False
    # still turns it off.
    extra = {"tcp_tune": True} if cfg.get("interface") == "socketcand" else {}
    if cfg.get("interface") == "socketcand":
        quiet_socketcand()
        kw = {**cfg, **dict(getattr(args, "bus_kwargs", None) or {})}
        if kw.get("host") is None or kw.get("port") is None:
            raise BadInput("socketcand needs host and port: --bus-kwargs host=HOST port=PORT")
        try:
            port = int(kw["port"])
        except (TypeError, ValueError):
            raise BadInput(f"socketcand port must be a number, got {kw['port']!r}") from None
        probe_socketcand(str(kw["host"]), port, getattr(args, "timeout", 1.0), where)
    try:
        bus = can.cli.create_bus_from_namespace(args, **extra)
    except argparse.ArgumentError as exc:
        cause = exc.__cause__ or exc
        raise ToolError(EXIT_BUS, f"cannot open the bus {where}: "
                                  f"{type(cause).__name__}: {cause}") from None
    except Exception as exc:  # interface back-ends raise all sorts
        raise ToolError(EXIT_BUS, f"cannot open the bus {where}: "
                                  f"{type(exc).__name__}: {exc}") from None
    rx_buffer = widen_rx_buffer(bus)
    channel = cfg.get("channel")
    try:
        link = Link(bus, proto, where, channel=None if channel is None
                    else str(channel), log_path=getattr(args, "log", None))
    except BaseException:
        bus.shutdown()
        raise
    link.rx_buffer_bytes = rx_buffer
    return link


#: The receive buffer asked for on a SocketCAN socket. The kernel's default
#: (rmem_default, often 208 KiB: about 250 CAN frames at their in-kernel
#: size) is half a second of this bus's traffic; a Python master that a
#: loaded machine stalls for longer loses frames in its socket. 4 MiB holds
#: several seconds.
RX_BUFFER_BYTES = 4 << 20
#: Python's socket module does not name SO_RCVBUFFORCE; Linux's generic
#: socket.h gives it 33 (the architectures Python runs SocketCAN on here).
SO_RCVBUFFORCE_LINUX = 33


def widen_rx_buffer(bus: can.BusABC) -> int | None:
    """Enlarge a SocketCAN bus's socket receive buffer; the size in force
    (bytes, as the kernel reports it) or None for other interfaces.

    SO_RCVBUFFORCE (root or CAP_NET_ADMIN) passes net.core.rmem_max;
    without it SO_RCVBUF is capped there."""
    sock = getattr(bus, "socket", None)
    if not isinstance(sock, socket.socket):
        return None
    force = getattr(socket, "SO_RCVBUFFORCE", SO_RCVBUFFORCE_LINUX
                    if sys.platform.startswith("linux") else None)
    try:
        if force is None:
            raise OSError("no SO_RCVBUFFORCE")
        sock.setsockopt(socket.SOL_SOCKET, force, RX_BUFFER_BYTES)
    except OSError:
        try:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RX_BUFFER_BYTES)
        except OSError:
            pass
    return sock.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF)
