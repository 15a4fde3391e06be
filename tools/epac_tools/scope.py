"""epac-master scope: the drive's telemetry plotted live.

A listener on the bus (python-can, as every epac-master command): it sends
nothing, so it runs beside whatever drives the axis (``epac-master run``, a
manual session with enable / param write, an identification), on a bus
that shows it every frame (socketcand: a second client; SocketCAN: another
socket). Each telemetry sample (TelemetryA, B, C, D of one Seq) gives a
point of six panels on a rolling time window: v and v_d, the error
e = v - v_d, the force u, alpha-hat (or the robust mode's model monitor,
TelemetryD FlagModelBad), the position, the drive's state. When the state
goes to Fault or QuickStopActive the plot freezes there (the window stops
rolling, the title says why and when), as a scope triggered on the event.

Display: a matplotlib window (any interactive backend, like odrivetool's
liveplotter) when there is a display, else (or with --png DIR) the
non-interactive Agg backend writes the frames as PNG files, DIR/frame-NNNN.png,
each with DIR/frame-NNNN.json: the data of every line as matplotlib holds
it, the time window, the state and the freeze.
"""

from __future__ import annotations

import argparse
import collections
import json
import math
import os
import sys
import threading
import time
from pathlib import Path

from .cli import positive_float
from .errors import EXIT_OK, EXIT_SILENT, ToolError
from .link import Link
from .protocol import (SAMPLE_NAMES, STATE_FAULT, STATE_QUICKSTOP, TELEMETRY_D, Decoded)

SCOPE_HELP = """\
Plot the node's telemetry live: v and v_d [m/s], the error e = v - v_d
[m/s], the force u [N], alpha-hat [-] (--monitor model: the robust mode's
model monitor, TelemetryD FlagModelBad), the position [m] and the state,
over a rolling window of --window s. The scope only listens: start it
beside epac-master run, a manual session or an identification on the same
bus (socketcand serves every client every frame). On a sample in Fault or
QuickStopActive the plot freezes there (the title says so); with --png it
then writes that frame and ends.

Without a display (no $DISPLAY / $WAYLAND_DISPLAY) or with --png DIR it
draws with matplotlib's Agg backend into DIR/frame-NNNN.png (--fps frames a
second) and DIR/frame-NNNN.json (the plotted data, window, state, freeze).
"""

#: Panels: (key, y label).
PANELS = (("v", "v, v_d [m/s]"), ("e", "e = v - v_d [m/s]"), ("u", "u [N]"),
          ("alpha", "alpha-hat [-]"), ("x", "position [m]"), ("state", "state"))


class Samples:
    """Telemetry samples joined by Seq (the four frames of one sample), in
    arrival order, kept for the window; the freeze on a fault."""

    def __init__(self, proto, node: int, window_s: float, monitor: str, freeze: bool):
        self.proto = proto
        self.node = node
        self.window_s = window_s
        self.monitor = monitor
        self.freeze_on_fault = freeze
        self.lock = threading.Lock()
        self.pending: dict[int, dict] = {}
        self.rows: collections.deque = collections.deque()
        self.t0: float | None = None
        self.count = 0
        self.frozen: dict | None = None      # {"t_s", "state", "fault"} once frozen
        self.state_text = "?"

    def __call__(self, d: Decoded) -> None:
        if d.node != self.node or d.name not in SAMPLE_NAMES:
            return
        with self.lock:
            if self.frozen is not None:
                return
            s = d.signals
            row = self.pending.setdefault(s["Seq"], {})
            row[d.name] = s
            row.setdefault("t", d.timestamp)
            if d.name == TELEMETRY_D:          # the sample's last frame
                self._complete(self.pending.pop(s["Seq"]))
                for seq in [k for k in self.pending if k != s["Seq"]][:-8]:
                    self.pending.pop(seq, None)   # frames of samples that never completed

    def _complete(self, row: dict) -> None:
        a, b, dd = row.get("TelemetryA"), row.get("TelemetryB"), row.get(TELEMETRY_D)
        if a is None or b is None:
            return
        if self.t0 is None:
            self.t0 = row["t"]
        t = row["t"] - self.t0
        alpha = float(dd["FlagModelBad"]) if self.monitor == "model" else b["AlphaHat"]
        x = dd["Position"] if dd["FlagPositionValid"] else math.nan
        state = int(dd["State"])
        self.rows.append((t, a["V"], a["Vd"], a["V"] - a["Vd"], b["U"], alpha, x, state))
        self.count += 1
        self.state_text = self.proto.state_name(state)
        if dd["FaultCode"]:
            self.state_text += f" ({self.proto.fault_name(dd['FaultCode'])})"
        while self.rows and self.rows[0][0] < t - self.window_s:
            self.rows.popleft()
        if self.freeze_on_fault and state in (STATE_FAULT, STATE_QUICKSTOP):
            self.frozen = {"t_s": t, "state": self.proto.state_name(state),
                           "fault": self.proto.fault_name(dd["FaultCode"])}

    def snapshot(self) -> tuple[list, dict | None, str, int]:
        with self.lock:
            return list(self.rows), self.frozen, self.state_text, self.count


class ScopeFigure:
    """The six panels and their lines; ``update`` redraws from samples."""

    def __init__(self, plt, samples: Samples, node: int):
        self.plt = plt
        self.samples = samples
        self.node = node
        self.fig, axes = plt.subplots(len(PANELS), 1, sharex=True, figsize=(9, 10))
        self.axes = dict(zip((k for k, _ in PANELS), axes))
        for key, label in PANELS:
            self.axes[key].set_ylabel(label)
            self.axes[key].grid(True, alpha=0.3)
        if samples.monitor == "model":
            self.axes["alpha"].set_ylabel("model monitor\n(FlagModelBad)")
        self.axes["state"].set_xlabel("t [s] (from the first sample)")
        names = [proto_name for proto_name in
                 (samples.proto.state_name(c) for c in range(5))]
        self.axes["state"].set_yticks(range(5), names, fontsize=7)
        self.lines = {
            "v": self.axes["v"].plot([], [], color="C0", label="v")[0],
            "vd": self.axes["v"].plot([], [], color="C1", ls="--", label="v_d")[0],
            "e": self.axes["e"].plot([], [], color="C3")[0],
            "u": self.axes["u"].plot([], [], color="C2")[0],
            "alpha": self.axes["alpha"].plot([], [], color="C4")[0],
            "x": self.axes["x"].plot([], [], color="C5")[0],
            "state": self.axes["state"].plot([], [], color="C7", drawstyle="steps-post")[0],
        }
        self.axes["v"].legend(loc="upper right", fontsize=8)
        self.fault_line = None
        self.fig.tight_layout(rect=(0, 0, 1, 0.97))

    def update(self) -> dict:
        rows, frozen, state_text, count = self.samples.snapshot()
        cols = list(zip(*rows)) if rows else [[] for _ in range(8)]
        t, v, vd, e, u, alpha, x, st = (list(c) for c in cols)
        for key, ys in (("v", v), ("vd", vd), ("e", e), ("u", u), ("alpha", alpha),
                        ("x", x), ("state", st)):
            self.lines[key].set_data(t, ys)
        if t:
            hi = t[-1] if frozen is None else frozen["t_s"]
            lo = hi - self.samples.window_s
            for key, ax in self.axes.items():
                ax.set_xlim(lo, hi + 1e-9)
                if key != "state":
                    ax.relim()
                    ax.autoscale_view(scalex=False)
            self.axes["state"].set_ylim(-0.5, 4.5)
        title = f"epac-master scope: node {self.node}, {state_text}, {count} samples"
        if frozen is not None:
            title = (f"FROZEN on {frozen['state']} ({frozen['fault']}) at t = "
                     f"{frozen['t_s']:.3f} s: node {self.node}, {count} samples")
            if self.fault_line is None:
                self.fault_line = [ax.axvline(frozen["t_s"], color="r", lw=1)
                                   for ax in self.axes.values()]
        self.fig.suptitle(title, fontsize=10)
        return {"title": title, "frozen": frozen, "state": state_text, "samples": count,
                "window_s": self.samples.window_s,
                "xlim": list(self.axes["v"].get_xlim()),
                "lines": {k: {"t": [float(a) for a in ln.get_xdata()],
                              "y": [float(b) for b in ln.get_ydata()]}
                          for k, ln in self.lines.items()}}


def _display_available() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def cmd_scope(args: argparse.Namespace, link: Link) -> int:
    import matplotlib
    png_dir = Path(args.png) if args.png else None
    if png_dir is None and not _display_available():
        png_dir = Path("scope-frames")
        print(f"epac-master scope: no display; writing PNG frames to {png_dir}/",
              file=sys.stderr)
    if png_dir is not None:
        matplotlib.use("Agg")
        png_dir.mkdir(parents=True, exist_ok=True)
    import matplotlib.pyplot as plt
    samples = Samples(link.proto, args.node, args.window, args.monitor, not args.no_freeze)
    link.handlers.append(samples)
    link.start()
    fig = ScopeFigure(plt, samples, args.node)
    period = 1.0 / args.fps
    end = math.inf if args.duration <= 0 else time.monotonic() + args.duration
    first_deadline = time.monotonic() + args.timeout
    n = 0
    if png_dir is None:
        plt.ion()
        plt.show(block=False)
    try:
        while time.monotonic() < end:
            link.check_bus()
            if samples.count == 0:
                if time.monotonic() > first_deadline:
                    raise ToolError(EXIT_SILENT, f"node {args.node} sends no telemetry: no "
                                    f"sample within {args.timeout:g} s on {link.where}")
                time.sleep(0.02)
                continue
            doc = fig.update()
            if png_dir is not None:
                stem = png_dir / f"frame-{n:04d}"
                fig.fig.savefig(f"{stem}.png", dpi=args.dpi)
                Path(f"{stem}.json").write_text(json.dumps(doc))
                n += 1
                if doc["frozen"] is not None or (args.frames and n >= args.frames):
                    break
                time.sleep(period)
            else:
                if not plt.fignum_exists(fig.fig.number):
                    break
                plt.pause(period)
    except KeyboardInterrupt:
        pass
    rows, frozen, state_text, count = samples.snapshot()
    where = f", {n} frame(s) in {png_dir}/" if png_dir is not None else ""
    print(f"node {args.node}: {count} samples{where}"
          + (f"; frozen on {frozen['state']} ({frozen['fault']}) at t = {frozen['t_s']:.3f} s"
             if frozen else f"; last state {state_text}"))
    return EXIT_OK


def add_scope_parser(subs, subcommand) -> None:
    raw = argparse.RawDescriptionHelpFormatter
    p = subcommand(subs, "scope", help="plot the telemetry live (window or PNG frames)",
                   description=SCOPE_HELP, formatter_class=raw)
    p.add_argument("--window", type=positive_float, default=5.0, metavar="S",
                   help="the rolling time window [s] (default 5)")
    p.add_argument("--duration", type=float, default=0.0, metavar="S",
                   help="how long to plot [s]; 0 = until the window is closed, Ctrl-C, or "
                        "(with --png) a freeze (default 0)")
    p.add_argument("--monitor", choices=("alpha", "model"), default="alpha",
                   help="the fourth panel: alpha-hat, or the robust mode's model monitor "
                        "(default alpha)")
    p.add_argument("--png", metavar="DIR",
                   help="write PNG frames (and their data as JSON) into DIR instead of a "
                        "window (the default without a display)")
    p.add_argument("--fps", type=positive_float, default=4.0, metavar="HZ",
                   help="frames per second (default 4)")
    p.add_argument("--frames", type=int, default=0, metavar="N",
                   help="with --png: stop after N frames (default 0 = no limit)")
    p.add_argument("--dpi", type=int, default=80, help="PNG resolution (default 80)")
    p.add_argument("--no-freeze", action="store_true",
                   help="keep rolling through a fault")
