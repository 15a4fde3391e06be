"""Figures of a run, as PNG (matplotlib, Agg backend).

They correspond to the paper's Figures 4-7 (section 4): velocity v with the
desired v_d, alpha with its estimate alpha_hat, plus the tracking error
v - v_d (in full and, on its own axis, settled: away from the steps of v_d),
the force u and the bristle deflection z with its estimate z_hat. alpha and
z are the plant's truth and exist only in a SIL trace.csv; from a CAN log
the estimates are plotted alone and labelled as estimates.

The drive's states shade every figure (from a log, or from the bus.log next
to a SIL trace): OperationEnabled, SwitchOnDisabled, QuickStopActive, Fault,
Stopping; where the state is unknown (before the first heartbeat) there is
no shade. A log's states are its TelemetryD States, sample by sample, where
it has them; otherwise the heartbeats' with the master's Command frames in
between (``logstate``). The axis position (TelemetryD Position, or the
plant's x_m of a trace) is a figure of its own. ``t_start``/``t_end`` crop
the figures to a time window.
"""

from __future__ import annotations

import math
from array import array
from pathlib import Path
from typing import Optional

import numpy as np

from .errors import BadInput
from .logstate import StateTimeline
from .logstats import Window
from .protocol import (BROADCAST_NODE, NODE_MAX, NODE_MIN, SAMPLE_NAMES, STATE_ENABLED,
                       TELEMETRY_D, TELEMETRY_NAMES, Decoder, decode_arrays)

FIGURES = ("velocity", "tracking_error", "alpha", "force", "z", "position")

#: Shade and legend text per State code.
STATE_SHADES = {0: ("#b0b0b0", "SwitchOnDisabled"), 1: ("#9be39b", "OperationEnabled"),
                2: ("#ffc266", "QuickStopActive"), 3: ("#ff8080", "Fault"),
                4: ("#80b0ff", "Stopping")}


#: the SetForce frame of protocol 6: the force alone [bytes]
FORCE_V6_LENGTH = 4


def series_from_log(path, db, node: Optional[int] = None, warn=None, progress=None,
                    origin: str = "first") -> dict:
    """Telemetry and states of one node as numpy arrays (t in s after the
    first frame, or after 0 with origin='zero').

    The arrays grow as compact float arrays (8 bytes a value), never as
    lists of frames. Keys: tA, v, vd (TelemetryA), tB, u, ahat (B), tC,
    zhat (C), tD, pos (D; pos NaN where the port has no position), seqA,
    seqB, seqD (each sample's telemetry Seq, shared by its A..D frames: the
    drive's own sample clock), tF, force, force_rate (the master's SetForce
    frames to the node: the force and its rate, 0 in a protocol 6 frame),
    params [(t, ParamId, Value)] (the node's ParamResponses with
    Status Ok, read or write: the values in force from t on), states
    [(t, State code)] at each change (TelemetryD's where the log has them,
    else the heartbeats' and the Command frames'), states_source
    ("TelemetryD", "Command frames", "heartbeat" or None), t_last, node.
    """
    from .logio import read_batches
    dec = Decoder(db)
    cols = {k: array("d") for k in ("tA", "v", "vd", "seqA", "tB", "u", "ahat", "seqB",
                                    "tC", "zhat", "tD", "pos", "seqD", "tF", "force",
                                    "force_rate")}
    keys = {"TelemetryA": (("tA", None), ("v", "V"), ("vd", "Vd"), ("seqA", "Seq")),
            "TelemetryB": (("tB", None), ("u", "U"), ("ahat", "AlphaHat"), ("seqB", "Seq")),
            "TelemetryC": (("tC", None), ("zhat", "ZHat")),
            TELEMETRY_D: (("tD", None), ("pos", "Position"), ("seqD", "Seq"))}
    force_spec = next((m for m in db.messages if m.name == "SetForce"), None)
    resp_spec = next((m for m in db.messages if m.name == "ParamResponse"), None)
    params: list = []
    d_states: list = []                       # TelemetryD's State at each change
    tl_states: list = []                      # the heartbeats' and commands'
    timeline = StateTimeline()
    choices = {int(k) for k in (db.get_message_by_name("Heartbeat")
                                .get_signal_by_name("State").choices or {})}
    cmd_spec = db.get_message_by_name("Command")
    t0 = None if origin == "first" else 0.0
    t_last = None
    chosen = node
    for batch in read_batches(path, warn=warn, progress=progress):
        if t0 is None:
            t0 = float(batch.t[0])
        t_last = float(batch.t[-1]) - t0
        ok = ~batch.err & ~batch.rtr & ~batch.ext
        node_of = (batch.arb >> 5).astype(np.int64)
        if chosen is None:
            for arb in np.unique(batch.arb[ok & ~batch.ext]):
                spec, n = dec.lookup(int(arb), False)
                if spec is not None and spec.name in TELEMETRY_NAMES and \
                        NODE_MIN <= n <= NODE_MAX:
                    chosen = n if chosen is None else min(chosen, n)
            if chosen is None:
                continue
        mine = ok & (node_of == chosen)
        events = []                           # (row, kind, value) of the timeline
        for name in SAMPLE_NAMES + ("Heartbeat",):
            spec = db.get_message_by_name(name)
            cmd = spec.frame_id & 0x1F
            rows = np.flatnonzero(mine & ((batch.arb & 0x1F) == cmd)
                                  & (batch.dlc >= spec.length))
            if rows.size == 0:
                continue
            sig = decode_arrays(spec, batch.data[rows])
            t = batch.t[rows] - t0
            if name == "Heartbeat":
                for r, st in zip(rows, sig["State"]):
                    if int(st) in choices:
                        events.append((int(r), 0, int(st)))
                continue
            if name == TELEMETRY_D:
                sig = dict(sig, Position=np.where(sig["FlagPositionValid"] != 0,
                                                  sig["Position"], np.nan))
                for ti, st in zip(t, sig["State"]):
                    if not d_states or d_states[-1][1] != int(st):
                        d_states.append((float(ti), int(st)))
            for key, signal in keys[name]:
                cols[key].frombytes(np.ascontiguousarray(
                    t if signal is None else sig[signal], dtype=np.float64).tobytes())
        for spec in (force_spec, resp_spec):
            if spec is None:
                continue
            # a SetForce of protocol 6 (4 bytes: the force, no rate) is read
            # as one with the rate 0: the drive then held each force
            least = FORCE_V6_LENGTH if spec is force_spec else spec.length
            rows = np.flatnonzero(mine & ((batch.arb & 0x1F) == (spec.frame_id & 0x1F))
                                  & (batch.dlc >= least))
            if rows.size == 0:
                continue
            sig = decode_arrays(spec, batch.data[rows])
            t = batch.t[rows] - t0
            if spec is force_spec:
                rate = (np.where(batch.dlc[rows] >= spec.length, sig["ForceRate"], 0.0)
                        if "ForceRate" in sig else np.zeros(rows.size))
                for key, col in (("tF", t), ("force", sig["Force"]), ("force_rate", rate)):
                    cols[key].frombytes(np.ascontiguousarray(col, dtype=np.float64).tobytes())
            else:
                params.extend((float(ti), int(pid), float(val)) for ti, pid, st, val in
                              zip(t, sig["ParamId"], sig["Status"], sig["Value"])
                              if int(st) == 0)
        cmd_rows = np.flatnonzero(ok & ((batch.arb & 0x1F) == (cmd_spec.frame_id & 0x1F))
                                  & ((node_of == chosen) | (node_of == BROADCAST_NODE))
                                  & (batch.dlc >= cmd_spec.length))
        if cmd_rows.size:
            codes = decode_arrays(cmd_spec, batch.data[cmd_rows])["Command"]
            events.extend((int(r), 1, int(c)) for r, c in zip(cmd_rows, codes))
        for r, kind, value in sorted(events):
            if kind == 0:
                timeline.heartbeat(value)
            else:
                timeline.command(value)
            if timeline.state is not None and (not tl_states
                                               or tl_states[-1][1] != timeline.state):
                tl_states.append((float(batch.t[r]) - t0, timeline.state))
    out = {k: np.frombuffer(v, dtype=float) if len(v) else np.zeros(0)
           for k, v in cols.items()}
    if d_states:
        out["states"], out["states_source"] = d_states, "TelemetryD"
    elif tl_states:
        out["states"] = tl_states
        out["states_source"] = "Command frames" if timeline.commands else "heartbeat"
    else:
        out["states"], out["states_source"] = [], None
    out["params"] = params
    out["t_last"] = t_last
    out["node"] = chosen
    out["source"] = "log"
    return out


def series_from_trace(cols: dict, states: Optional[list] = None) -> dict:
    """A SIL trace (read_trace columns) in the same keys, plus truth alpha, z;
    ``states`` from the run's bus.log if there is one."""
    t = cols["t"]
    has_x = "x_m" in cols
    return {"tA": t, "v": cols["v"], "vd": cols["vd"], "tB": t, "u": cols["u"],
            "ahat": cols["ahat"], "tC": t, "zhat": cols["zhat"],
            "tD": t if has_x else np.zeros(0), "pos": cols["x_m"] if has_x else np.zeros(0),
            "alpha": cols["alpha"], "z": cols["z"], "node": None,
            "states": states or [], "t_last": float(t[-1]) if len(t) else None,
            "source": "trace"}


def settled_mask(t: np.ndarray, vd: np.ndarray, edge_window_s: float,
                 edge_jump_m_per_s: float, starts=()) -> np.ndarray:
    """True for the samples at least edge_window_s after the last step of
    v_d (a change between samples larger than edge_jump_m_per_s), after the
    first sample (the drive starts from rest) and after each time in
    ``starts`` (the drive enabled)."""
    if len(t) == 0 or edge_window_s <= 0:
        return np.ones(len(t), dtype=bool)
    jump = np.concatenate(([True], np.abs(np.diff(vd)) > edge_jump_m_per_s))
    for t_on in starts:
        k = int(np.searchsorted(t, t_on))
        if k < len(t):
            jump[k] = True
    last = np.maximum.accumulate(np.where(jump, t, -np.inf))
    return (t - last) >= edge_window_s - Window.SLACK_S   # the report's edge rule


def plot_series(s: dict, out_dir: Path, title: str = "", t_start: Optional[float] = None,
                t_end: Optional[float] = None, edge_window_s: float = 0.2,
                edge_jump_m_per_s: float = 2.0) -> list[Path]:
    """Write the PNG figures into out_dir; returns their paths."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    out_dir = Path(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BadInput(f"{out_dir}: cannot create output folder ({exc})") from None
    if len(s["tA"]) == 0 and len(s["tB"]) == 0:
        raise BadInput(f"{title or 'input'}: no telemetry to plot")
    lo = -math.inf if t_start is None else t_start
    hi = math.inf if t_end is None else t_end
    if not hi > lo:
        raise BadInput(f"plot: --t-end ({hi:g} s) must be after --t-start ({lo:g} s)")

    def cut(tkey, *keys):
        t = s[tkey]
        m = (t >= lo) & (t <= hi)
        return (t[m],) + tuple(s[k][m] for k in keys)

    tA, v, vd = cut("tA", "v", "vd")
    tB, u, ahat = cut("tB", "u", "ahat")
    tC, zhat = cut("tC", "zhat")
    if len(tA) == 0 and len(tB) == 0:
        raise BadInput(f"{title or 'input'}: no telemetry between {lo:g} s and {hi:g} s")
    x_lo = max(lo, min(x[0] for x in (tA, tB, tC) if len(x)))
    x_hi = min(hi, max(x[-1] for x in (tA, tB, tC) if len(x)))
    from_trace = s.get("source") == "trace"
    spans = _state_spans(s.get("states") or [], s.get("t_last"), x_lo, x_hi)
    written = []
    suffix = f" - {title}" if title else ""

    def shade(ax):
        seen = {}
        for a, b, st in spans:
            color, name = STATE_SHADES.get(st, ("#d0d0ff", f"state {st}"))
            ax.axvspan(a, b, color=color, alpha=0.25, linewidth=0, zorder=0)
            seen[name] = color
        return [Patch(color=c, alpha=0.4, label=f"state {n}") for n, c in seen.items()]

    def finish(fig, axes, name, state_note=True):
        for ax in axes:
            ax.set_xlim(x_lo, x_hi)
            ax.grid(True, alpha=0.3)
        axes[-1].set_xlabel("time t [s]")
        if state_note and not spans:
            axes[0].text(0.99, 0.02, "no drive states" + (" (trace only)" if from_trace
                                                          else ""),
                         transform=axes[0].transAxes, ha="right", va="bottom",
                         fontsize=8, color="0.4")
        fig.tight_layout()
        path = out_dir / f"{name}.png"
        fig.savefig(path, format="png")
        plt.close(fig)
        written.append(path)

    def single(name, ylabel, curves, fig_title):
        fig, ax = plt.subplots(figsize=(9, 4.8), dpi=100)
        patches = shade(ax)
        for t, y, label, style in curves:
            if len(t):
                ax.plot(t, y, style, label=label, linewidth=1.0)
        ax.set_ylabel(ylabel)
        ax.set_title(fig_title + suffix)
        ax.legend(handles=ax.get_legend_handles_labels()[0] + patches, loc="best",
                  fontsize=8)
        finish(fig, [ax], name)

    single("velocity", "velocity [m/s]",
           [(tA, vd, "desired $v_d$", "--"), (tA, v, "measured $v$", "-")],
           "Velocity tracking (cf. Figs. 4, 6)")

    # tracking error: in full, and settled on its own axis
    e = v - vd
    enabled_at = [a for a, _, st in spans if st == STATE_ENABLED]
    settled = settled_mask(tA, vd, edge_window_s, edge_jump_m_per_s, enabled_at)
    if spans:                # only where the drive is enabled (Stopping: a ramp, left out)
        on = np.zeros(len(tA), dtype=bool)
        for a, b, st in spans:
            if st == STATE_ENABLED:
                on |= (tA >= a) & (tA < b)
        settled &= on
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 6.4), dpi=100, sharex=True)
    patches = shade(ax1)
    shade(ax2)
    ax1.plot(tA, e, "-", linewidth=1.0, label=r"$v - v_d$")
    ax1.set_ylabel(r"$v - v_d$ [m/s]")
    ax1.set_title("Tracking error" + suffix)
    ax1.legend(handles=ax1.get_legend_handles_labels()[0] + patches, loc="best", fontsize=8)
    es = np.where(settled, e, np.nan)
    ax2.plot(tA, es, "-", linewidth=1.0, color="C1",
             label=("settled" + (", OperationEnabled only" if spans else "")
                    + rf": {edge_window_s:g} s after the start, each Enable and "
                    rf"each step of $v_d$ (> {edge_jump_m_per_s:g} m/s) left out"))
    finite = es[np.isfinite(es)]
    if finite.size:
        pad = 0.1 * (float(finite.max() - finite.min()) or abs(float(finite.max())) or 1e-6)
        ax2.set_ylim(float(finite.min()) - pad, float(finite.max()) + pad)
    ax2.set_ylabel(r"settled $v - v_d$ [m/s]")
    ax2.legend(loc="best", fontsize=8)
    finish(fig, [ax1, ax2], "tracking_error")

    if "alpha" in s:
        talpha, alpha = cut("tA", "alpha")
        single("alpha", r"$\alpha$, $\hat\alpha$ [-]",
               [(talpha, alpha, r"$\alpha$ (plant, eq. (7))", "-"),
                (tB, ahat, r"estimate $\hat\alpha$ (eq. (17))", "-")],
               "Adaptation (cf. Figs. 5, 7)")
    else:
        single("alpha", r"estimate $\hat\alpha$ [-]",
               [(tB, ahat, r"$\hat\alpha$ (TelemetryB AlphaHat)", "-")],
               "Adaptation: the estimate (the log has no plant alpha; cf. Figs. 5, 7)")
    single("force", "force u [N]", [(tB, u, "u (TelemetryB U)" if not from_trace
                                      else "u", "-")], "Control force")
    if "z" in s:
        tz, z = cut("tA", "z")
        single("z", r"bristle deflection $z$, estimate $\hat z$ [m]",
               [(tz, z, "z (plant)", "-"), (tC, zhat, r"estimate $\hat z$ (eq. (14))", "-")],
               "Bristle deflection and its estimate")
    else:
        single("z", r"bristle deflection estimate $\hat z$ [m]",
               [(tC, zhat, r"$\hat z$ (TelemetryC ZHat)", "-")],
               "Bristle deflection estimate (the log has no plant z)")
    tD, pos = cut("tD", "pos") if "tD" in s else (np.zeros(0), np.zeros(0))
    if len(tD) and np.isfinite(pos).any():
        single("position", "axis position [m]",
               [(tD, pos, "x (plant)" if from_trace else "TelemetryD Position", "-")],
               "Axis position")
    return written


def _state_spans(states: list, t_last: Optional[float], lo: float, hi: float) -> list:
    """[(start, end, state)] of the heartbeat states, cut to [lo, hi]."""
    spans = []
    for i, (t, st) in enumerate(states):
        end = states[i + 1][0] if i + 1 < len(states) else (t_last if t_last is not None
                                                            else hi)
        a, b = max(t, lo), min(end, hi)
        if b > a:
            spans.append((a, b, st))
    return spans
