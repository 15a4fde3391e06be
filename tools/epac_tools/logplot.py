"""Figures of a run, as PNG (matplotlib, Agg backend).

They correspond to the paper's Figures 4-7 (section 4): velocity v with the
desired v_d, alpha with its estimate alpha_hat, plus the tracking error
v - v_d, the force u and the bristle deflection z with its estimate z_hat.
alpha and z are the plant's truth and exist only in a SIL trace.csv; from a
CAN log the estimates are plotted alone.
"""

from __future__ import annotations

from array import array
from pathlib import Path
from typing import Optional

import numpy as np

from .errors import BadInput
from .protocol import TELEMETRY_NAMES, Decoder

FIGURES = ("velocity", "tracking_error", "alpha", "force", "z")


def series_from_log(path, db, node: Optional[int] = None, warn=None,
                    progress=None) -> dict:
    """Telemetry of one node as numpy arrays (t in s after the first frame).

    The arrays grow as compact float arrays (8 bytes a value), never as
    lists of frames. Keys: tA, v, vd (TelemetryA), tB, u, ahat (B), tC,
    zhat (C).
    """
    from .logio import read_frames
    dec = Decoder(db)
    cols = {k: array("d") for k in ("tA", "v", "vd", "tB", "u", "ahat", "tC", "zhat")}
    t0 = None
    chosen = node
    for msg, _ in read_frames(path, warn=warn, progress=progress):
        if t0 is None:
            t0 = msg.timestamp
        if msg.is_error_frame or msg.is_remote_frame:
            continue
        m, n = dec.lookup(msg.arbitration_id, msg.is_extended_id)
        if m is None or m.name not in TELEMETRY_NAMES:
            continue
        if chosen is None:
            chosen = n
        if n != chosen:
            continue
        _, _, s, _ = dec.decode(msg)
        if s is None:
            continue
        t = msg.timestamp - t0
        if m.name == "TelemetryA":
            cols["tA"].append(t), cols["v"].append(s["V"]), cols["vd"].append(s["Vd"])
        elif m.name == "TelemetryB":
            cols["tB"].append(t), cols["u"].append(s["U"]), cols["ahat"].append(s["AlphaHat"])
        else:
            cols["tC"].append(t), cols["zhat"].append(s["ZHat"])
    out = {k: np.frombuffer(v, dtype=float) if len(v) else np.zeros(0)
           for k, v in cols.items()}
    out["node"] = chosen
    return out


def series_from_trace(cols: dict) -> dict:
    """A SIL trace (read_trace columns) in the same keys, plus truth alpha, z."""
    t = cols["t"]
    return {"tA": t, "v": cols["v"], "vd": cols["vd"], "tB": t, "u": cols["u"],
            "ahat": cols["ahat"], "tC": t, "zhat": cols["zhat"],
            "alpha": cols["alpha"], "z": cols["z"], "node": None}


def plot_series(s: dict, out_dir: Path, title: str = "") -> list[Path]:
    """Write the PNG figures into out_dir; returns their paths."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BadInput(f"{out_dir}: cannot create output folder ({exc})") from None
    if len(s["tA"]) == 0 and len(s["tB"]) == 0:
        raise BadInput(f"{title or 'input'}: no telemetry to plot")
    written = []

    def figure(name, ylabel, curves, fig_title):
        fig, ax = plt.subplots(figsize=(8, 4.5), dpi=100)
        for t, y, label, style in curves:
            if len(t):
                ax.plot(t, y, style, label=label, linewidth=1.0)
        ax.set_xlabel("time t [s]")
        ax.set_ylabel(ylabel)
        ax.set_title(f"{fig_title}{' - ' + title if title else ''}")
        ax.grid(True, alpha=0.3)
        if len(curves) > 1:
            ax.legend(loc="best")
        fig.tight_layout()
        path = out_dir / f"{name}.png"
        fig.savefig(path, format="png")
        plt.close(fig)
        written.append(path)

    figure("velocity", "velocity [m/s]",
           [(s["tA"], s["vd"], "desired $v_d$", "--"), (s["tA"], s["v"], "measured $v$", "-")],
           "Velocity tracking (cf. Figs. 4, 6)")
    figure("tracking_error", r"$v - v_d$ [m/s]",
           [(s["tA"], s["v"] - s["vd"], r"$v - v_d$", "-")], "Tracking error")
    alpha = [(s["tB"], s["ahat"], r"estimate $\hat\alpha$", "-")]
    if "alpha" in s:
        alpha.insert(0, (s["tA"], s["alpha"], r"true $\alpha$ (plant)", "-"))
    figure("alpha", r"$\alpha$, $\hat\alpha$ [-]", alpha, "Adaptation (cf. Figs. 5, 7)")
    figure("force", "force u [N]", [(s["tB"], s["u"], "u", "-")], "Control force")
    z = [(s["tC"], s["zhat"], r"estimate $\hat z$", "-")]
    if "z" in s:
        z.insert(0, (s["tA"], s["z"], "true z (plant)", "-"))
    figure("z", "bristle deflection [m]", z, "Bristle deflection")
    return written
