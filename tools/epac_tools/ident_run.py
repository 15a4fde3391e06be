"""epac-ident run: the identification plan on a live drive, over any bus
python-can opens (the options are epac-master's), then the fit of its log.

Steps (docs/tools.md "epac-ident"):

1. wait for the drive's heartbeat; refuse a drive that is enabled (the run
   configures it) or in Fault/QuickStopActive (with the command that clears
   it);
2. read, then write, what the run needs: mode pi, force_max, v_max, a_max,
   the travel as pos_min/pos_max (the drive brakes before either end and
   refuses set-points beyond, whatever this tool sends) and telemetry_hz;
3. Enable, then stream each segment's set-points (``ident.profile``) as
   SetVelocity frames on absolute deadlines, a progress bar per segment,
   moving the axis to each segment's start first when it drifted; then,
   with f_m from the holds streamed so far, the force segments (ramps and a
   reversal at rest, ``ident.force_profile``) as SetForce frames in the
   drive's force mode (each straight piece asked for as its end force at
   its rate: the drive runs the ramps, ``force_frames``), each from rest
   and ended early at the first sign of sliding (a
   drive whose DBC has no force mode: they are skipped, and run.json says
   so);
4. stop at the end, or at once on a fault, a travel-limit brake, a lost
   heartbeat or Ctrl-C / SIGTERM: Disable, which the drive carries out as a
   controlled stop within its force limit, and wait for SwitchOnDisabled;
5. write back every parameter it changed, close the log (``DIR/ident.log``,
   every frame in both directions), and fit it (``ident_fit``): whatever
   the run got through is fitted, ``DIR/ident.json`` and the PNG are
   written even after a stop, and ``DIR/run.json`` says how the run ended.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import threading
import time
from pathlib import Path

import numpy as np

from . import ident, ident_fit
from .commands import (_sigterm_as_interrupt, ask, command_and_confirm, describe_state,
                       param_access, wait_alive)
from .errors import (EXIT_BAD_INPUT, EXIT_CHECK_FAILED, EXIT_DRIVE, EXIT_INTERRUPTED,
                     EXIT_OK, EXIT_SILENT, BadInput, ToolError)
from .link import Link, open_link
from .protocol import (DEVICE_TYPE_EPAC, load_dbc, STATE_DISABLED, STATE_ENABLED, STATE_FAULT, STATE_QUICKSTOP,
                       MODE_CODES, MODE_NAMES, Decoded)

PROG = "epac-ident run"

#: the oldest protocol whose SetForce carries ForceRate (the drive runs the
#: force ramps, firmware/protocol/epac.dbc); a drive of an older one refuses
#: the run's 8-byte SetForce by its length, and its watchdog would fault the
#: force segments
FORCE_RATE_PROTOCOL = 7

#: heartbeats that may be missed before the run stops (the drive's own
#: watchdog stops it sooner when the master's frames stop reaching it)
LOST_HEARTBEATS = 3
#: ... and never less than this long [s, wall clock] (a drive emulated
#: faster than real time beats more often than a host can be sure to look)
LOST_FLOOR_S = 0.3
#: the drive's clock is measured over at least this long [s, wall clock]
#: and this many heartbeats before the run streams
CLOCK_MEASURE_S = 0.5
CLOCK_MEASURE_HEARTBEATS = 5
#: a drive whose clock runs more than this much faster than the wall clock
#: is an emulation (epac-sil --live --rtf): the run paces its frames on the
#: drive's clock, and widens the drive's watchdog by the same factor so it
#: keeps the margin it has in wall time, twice over (a host that keeps
#: up with a drive ten times faster than real time has a tenth of the
#: slack)
CLOCK_FAST = 1.5
WATCHDOG_WIDEN = 2.0
#: the run paces its frames on the drive's clock: frame k goes when that
#: clock reaches its time less DRIVE_LEAD_S [s] (it must arrive before the
#: drive needs it), looking every PACE_POLL_S [s, wall] at most.  The clock
#: is the wall clock at the drive's measured rate, never more than
#: DRIVE_AHEAD_MAX_S [s] ahead of the drive's samples (``_Watch.drive_now``,
#: which runs on from the last sample for at most DRIVE_AHEAD_SAMPLES
#: sample periods)
DRIVE_LEAD_S = 2.0e-3
PACE_POLL_S = 2.0e-3
DRIVE_AHEAD_SAMPLES = 2.0
DRIVE_AHEAD_MAX_S = 0.1
#: a sample read more than this late by its own timestamp [s, wall] says
#: nothing of the host's clock (a bus that stamps on its own): not used
BACKLOG_MAX_S = 1.0
#: the telemetry the run asks for, in samples a second of wall clock, at
#: most (a host decodes some 10 000 frames a second; a sample is 4)
TELEMETRY_WALL_HZ = 2000.0


class _Watch:
    """What the main thread needs to know of the drive between frames (fed
    in the Notifier thread): its last heartbeat and when it came, its last
    TelemetryD state and flags."""

    def __init__(self, node: int):
        self.node = node
        self.lock = threading.Lock()
        self.hb: Decoded | None = None
        self.hb_at = time.monotonic()
        self.state_d: int | None = None
        self.travel_brake = False
        self.samples = 0
        self.position: tuple[float, bool] | None = None   # (x [m], valid)
        self.sample_seen = threading.Event()
        self.v = 0.0                                       # the last TelemetryA V [m/s]
        # the telemetry so far, as ident_fit reads a log (series_of)
        self.cols: dict[str, list] = {k: [] for k in ("tA", "v", "vd", "seqA", "tB", "u",
                                                      "seqB")}
        self.hb_counts: list[tuple[float, int]] = []      # (wall time, Counter)
        self.sample_period_s = 0.0                         # the drive's, once read
        self.clock_rate = 1.0                              # drive s per wall s, once timed
        # the drive's clock: its samples so far (the telemetry Seq, unwrapped)
        # and when the last came (wall)
        self.sample_count = 0
        self.last_seq: int | None = None
        self.sample_at: float | None = None
        # how long [s, wall] the last sample waited before it was read: its
        # age by its own timestamp when it came (time.time() less the
        # frame's), less the least such age so far (a bus whose timestamps
        # run on another clock, a fixed offset from the host's, adds
        # nothing); 0 where a bus gives no usable timestamps
        self.backlog_s = 0.0
        self.age_min_s = math.inf

    def __call__(self, d: Decoded) -> None:
        if d.node != self.node:
            return
        with self.lock:
            if d.name == "Heartbeat":
                self.hb = d
                self.hb_at = time.monotonic()
                self.hb_counts.append((self.hb_at, int(d.signals["Counter"])))
            elif d.name == "TelemetryA":
                now = time.monotonic()
                self.v = float(d.signals["V"])
                self.cols["tA"].append(now)
                self.cols["v"].append(self.v)
                self.cols["vd"].append(float(d.signals["Vd"]))
                seq = int(d.signals["Seq"])
                self.cols["seqA"].append(seq)
                if self.last_seq is not None:
                    self.sample_count += (seq - self.last_seq) % 256
                self.last_seq, self.sample_at = seq, now
                age = time.time() - d.timestamp
                if math.isfinite(age) and abs(age) < BACKLOG_MAX_S:
                    self.age_min_s = min(self.age_min_s, age)
                    self.backlog_s = min(age - self.age_min_s, BACKLOG_MAX_S)
                else:
                    self.backlog_s = 0.0
            elif d.name == "TelemetryB":
                self.cols["tB"].append(time.monotonic())
                self.cols["u"].append(float(d.signals["U"]))
                self.cols["seqB"].append(int(d.signals["Seq"]))
            elif d.name == "TelemetryD":
                self.state_d = int(d.signals["State"])
                self.travel_brake = self.travel_brake or bool(d.signals["FlagTravelBrake"])
                self.samples += 1
                self.position = (float(d.signals["Position"]),
                                 bool(d.signals["FlagPositionValid"]))
                self.sample_seen.set()

    def series_of(self) -> dict:
        """The telemetry so far as ``logplot.series_from_log`` gives a log's,
        on the drive's clock (``ident_fit.to_drive_clock``)."""
        with self.lock:
            s = {k: np.array(v, dtype=float) for k, v in self.cols.items()}
            period = self.sample_period_s
        if period > 0.0:
            s, _ = ident_fit.to_drive_clock(s, [(-math.inf, period)])
        return s

    def drive_now(self) -> float | None:
        """The drive's clock now [s]: its last sample's time, plus the wall
        time it waited to be read (``backlog_s``: a reader behind on a
        loaded host reads samples the drive sent a while ago) and the wall
        time since, at the clock's rate (that part at most
        DRIVE_AHEAD_SAMPLES periods: a drive that stopped sending has
        stopped, as far as the run can tell); None before the clock is
        known."""
        with self.lock:
            n, at, period, rate, backlog = (self.sample_count, self.sample_at,
                                            self.sample_period_s, self.clock_rate,
                                            self.backlog_s)
        if at is None or period <= 0.0:
            return None
        ahead = min((time.monotonic() - at) * rate, DRIVE_AHEAD_SAMPLES * period)
        return n * period + backlog * rate + ahead

    def position_now(self) -> tuple[float, bool] | None:
        """The last position (x [m], valid), moved on at the last measured
        velocity over the wait it had before it was read (``backlog_s``)."""
        with self.lock:
            pos, v, backlog, rate = self.position, self.v, self.backlog_s, self.clock_rate
        if pos is None:
            return None
        return (pos[0] + v * backlog * rate, pos[1])

    def timed_rate(self, hb_s: float, since: float) -> tuple[float, int]:
        """How fast the drive's clock runs against the wall clock, from the
        heartbeats' Counter (one a heartbeat period of the drive's) since
        the wall time ``since``: (rate, heartbeats it is judged on)."""
        with self.lock:
            hb = [(t, c) for t, c in self.hb_counts if t >= since]
        if len(hb) < 2:
            return math.nan, len(hb)
        counts = sum((b[1] - a[1]) % 256 for a, b in zip(hb, hb[1:]))
        return counts * hb_s / max(hb[-1][0] - hb[0][0], 1e-9), len(hb)

    def trouble(self, proto, heartbeat_s: float) -> str | None:
        """Why the run must stop now, or None."""
        with self.lock:
            hb, hb_at, state_d, brake = self.hb, self.hb_at, self.state_d, self.travel_brake
        if hb is not None and hb.signals["State"] in (STATE_FAULT, STATE_QUICKSTOP):
            return f"the drive went to {describe_state(proto, hb)}"
        if state_d in (STATE_FAULT, STATE_QUICKSTOP):
            return f"the drive went to {proto.state_name(state_d)} (telemetry)"
        if brake:
            return "the drive braked for a travel limit"
        if time.monotonic() - hb_at > max(LOST_HEARTBEATS * heartbeat_s, LOST_FLOOR_S):
            return f"no heartbeat for {time.monotonic() - hb_at:.2f} s: lost"
        return None


def _require_disabled(link: Link, node: int, hb: Decoded) -> None:
    """The run configures the drive: it must be SwitchOnDisabled; else an
    error that names the command that gets it there."""
    state = hb.signals["State"]
    if state == STATE_DISABLED:
        return
    fix = "clear" if state in (STATE_FAULT, STATE_QUICKSTOP) else "disable"
    raise ToolError(EXIT_DRIVE, f"node {node} is {describe_state(link.proto, hb)}; the run "
                                f"configures the drive, so it must be SwitchOnDisabled: "
                                f"epac-master {fix} --node {node} first")


def _require_protocol(link: Link, node: int, timeout: float) -> dict:
    """The drive's Version: an epac drive of FORCE_RATE_PROTOCOL or later,
    else an error that says which it is (asked before anything is written)."""
    s = ask(link, node, "VersionQuery", "Version", timeout).signals
    fw = f"{s['FwMajor']}.{s['FwMinor']}.{s['FwPatch']}"
    if s["DeviceType"] != DEVICE_TYPE_EPAC:
        raise ToolError(EXIT_DRIVE, f"node {node} is not an epac drive (device type "
                                    f"0x{s['DeviceType']:04X})")
    if s["ProtocolVersion"] < FORCE_RATE_PROTOCOL:
        raise ToolError(EXIT_DRIVE, f"node {node} runs firmware {fw}, protocol "
                                    f"{s['ProtocolVersion']}; epac-ident run needs protocol "
                                    f"{FORCE_RATE_PROTOCOL} or later (SetForce with ForceRate): "
                                    f"flash firmware 0.9.0 or later")
    return {"firmware": fw, "protocol": s["ProtocolVersion"]}


def _position(watch: _Watch, node: int, timeout: float) -> float:
    """The axis position [m] from the drive's next TelemetryD; the run
    needs one (an axis without a position cannot keep to its travel)."""
    watch.sample_seen.clear()
    if not watch.sample_seen.wait(timeout):
        raise ToolError(EXIT_SILENT, f"node {node} sent no TelemetryD within {timeout:g} s")
    with watch.lock:
        x, valid = watch.position
    if not valid:
        raise ToolError(EXIT_DRIVE, f"node {node} has no valid position: the run keeps to "
                                    f"the travel by it")
    return x


def _set_params(link: Link, node: int, values: dict, timeout: float) -> dict:
    """Read each parameter, then write it; the values in force before, for
    the restore (only those written)."""
    proto = link.proto
    saved: dict = {}
    for name, value in values.items():
        pid = proto.param_ids[name]
        before = param_access(link, node, pid, None, timeout).signals["Value"]
        param_access(link, node, pid, float(value), timeout)
        saved[name] = before
    return saved


def _restore(link: Link, node: int, saved: dict, timeout: float) -> list[str]:
    """Write back what the run changed (``write_params``, from the last
    changed); the failures."""
    return write_params(link, node, dict(reversed(list(saved.items()))), timeout)


def write_params(link: Link, node: int, values: dict, timeout: float) -> list[str]:
    """Write every value as one atomic set (``paramtree.apply_atomic``: the
    drive validates the whole configuration once, at the commit, and
    applies all or nothing), or, on a drive whose protocol has no atomic
    sets, in an order it takes: it validates the whole configuration at
    each write (a model mass with another mass's observer gains is
    unstable), so a refused write waits for the others and is tried again,
    pass after pass, while a pass writes something.  The failures
    ("name: why") of what could not be written ("*: why" for a refused
    set, of which nothing was written)."""
    if "ParamStage" in {m.name for m in link.proto.db.messages}:
        from .paramtree import apply_atomic
        try:
            apply_atomic(link, node, [(n, float(v), "epac-ident") for n, v in values.items()],
                         timeout, say=lambda _m: None)
        except ToolError as exc:
            if exc.code == EXIT_SILENT:
                raise
            return [f"*: {exc.message}"]
        return []
    pending = dict(values)
    why: dict = {}
    while pending:
        progress = False
        for name, value in list(pending.items()):
            try:
                param_access(link, node, link.proto.param_ids[name], float(value), timeout)
            except ToolError as exc:
                if exc.code == EXIT_SILENT:
                    raise
                why[name] = exc.message
                continue
            del pending[name]
            progress = True
        if not progress:
            break
    return [f"{n}: {why[n]}" for n in pending]


def _save_then_write(link: Link, node: int, values: dict, saved: dict,
                     timeout: float) -> None:
    """What the run changes, read first into ``saved`` (once: the value
    before the run), then written (``write_params``); a ToolError names
    what was refused."""
    for name in values:
        if name not in saved:
            saved[name] = _read(link, node, name, timeout)
    failed = write_params(link, node, values, timeout)
    if failed:
        raise ToolError(EXIT_DRIVE, f"node {node} refused " + "; ".join(failed))


def _progress(total: int, label: str, quiet: bool):
    if quiet or not sys.stderr.isatty():
        return None
    from tqdm import tqdm
    return tqdm(total=total, desc=label, unit="frame", leave=False, file=sys.stderr)


#: a segment starts from where the plan says; the axis further off than
#: this [m] (the velocity loop's error integrates: holds that stuck and
#: slipped fall short) is moved there first
DRIFT_M = 1.0e-3


#: a force segment ends early when the axis slides (break-away): a travel
#: from the segment's start above BREAKAWAY_M (pre-sliding stays within
#: f_M / sigma0, a few mm at the softest) or a speed above BREAKAWAY_V (a
#: stiff contact released rings at some 0.1 m/s: speed alone says nothing)
BREAKAWAY_V = 0.5
BREAKAWAY_M = 5.0e-3
#: the force comes back to 0 over this long after a break-away [s]
BREAKAWAY_RAMP_S = 0.05
#: in the force mode at f_d = 0 this long before the first force segment,
#: for the bristles' spring-back from the PI mode's holding force to ring
#: out [s]
FORCE_SETTLE_S = 0.5

#: a break-away segment ends at the first sign of sliding: a speed above
#: this [m/s] (pre-sliding creeps at the ramp's rate over sigma0, a few
#: mm/s at the softest bristles); the force drops to 0 at once and stays
#: there BREAKAWAY_REST_S [s] of the drive's clock
BREAKAWAY_SLIP_V = 0.03
BREAKAWAY_REST_S = 0.3

#: every force segment starts from rest: 0 N until the axis has moved at
#: most REST_M over the last REST_WINDOW_S of the drive's clock (a few
#: encoder counts: an axis still creeping from the segment before, or a
#: soft pre-sliding spring still ringing, would break away early or start
#: the output-error fit from a state it does not know), for at most
#: REST_MAX_S; an axis not at rest by then starts the segment anyway, and
#: run.json says so (the segment's "rest", the run's "not_at_rest")
REST_M = 5.0e-6
REST_WINDOW_S = 0.2
REST_MAX_S = 2.0


def slows(before: dict, after: dict) -> bool:
    """Whether the set-point after (a SetVelocity's or a SetForce's
    signals) brings the axis nearer rest than before: a smaller speed or
    force, or the other sign."""
    key = "Vd" if "Vd" in after else "Force"
    if key not in before:
        return False
    a, b = float(before[key]), float(after[key])
    return abs(b) < abs(a) or a * b < 0.0


#: a segment ends by distance (``_paced``) once the axis has come further
#: than the plan by AHEAD_SLACK_M plus AHEAD_SLACK_S [s] at its speed (the
#: loop's own ripple about the set-point's path is not a late frame)
AHEAD_SLACK_M = 1.0e-3
AHEAD_SLACK_S = 0.01


def _came_as_far(watch: _Watch, x0: float, dx_m: float, v: float) -> bool:
    """Whether the axis, moving at the set-point v, has come dx_m [m] from
    x0, and the slack, by its last valid position (never at v = 0)."""
    pos = watch.position_now()
    if pos is None or not pos[1] or v == 0.0:
        return False
    ahead = (pos[0] - x0 - dx_m) * math.copysign(1.0, v)
    return ahead >= AHEAD_SLACK_M + abs(v) * AHEAD_SLACK_S


def _paced(args, link: Link, watch: _Watch, frames, info: dict, entry: dict, label: str,
           stop_early=None, plan_x=None) -> str | None:
    """Send frames (a list of (message, signals)) on absolute deadlines of
    the drive's clock (``_Watch.drive_now``: a drive that runs slower or
    faster than the wall clock, a live SIL behind its --rtf, is fed at its
    own pace), frame k at t0 + k / rate; a slot missed entirely is skipped,
    never sent late.  A frame that brings the axis nearer rest (``slows``)
    goes on the wall clock's schedule at the drive's measured rate, never
    held for samples that lag.  After each frame: the drive's trouble ends the run (returned),
    stop_early(k) -> True ends the stream (None returned).  A progress bar
    per call on a terminal.

    The clock the frames go by follows the drive's samples wherever they
    show it ahead of the wall clock at the rate measured before the run (a
    live SIL that ran slow while its host was loaded, then caught up, would
    otherwise be fed its deceleration late: at --rtf 10 a rate 20 % low is
    a hold 0.3 s longer at the end of 1.5 s).  With plan_x (the planned
    displacement [m] from the first frame's start at each frame), a segment
    also ends by distance: once the measured position has come as far as
    the plan has at the next frame that slows the axis, that frame goes at
    once and the rest follow from it (run.json counts ``ended_by_position``):
    an axis never runs further than the plan because the frames were late."""
    period = 1.0 / args.rate                      # [s of the drive's clock]
    hb_s = args.heartbeat_ms / 1e3 / args.clock_rate
    bar = _progress(len(frames), label, args.quiet)
    t0 = watch.drive_now()
    wall0 = time.perf_counter()
    base = t0 if t0 is not None else 0.0
    lead = 0.0        # [s] the wall clock's estimate moved on to the drive's samples
    early = 0.0       # [s] the frames after a jump by distance go this much sooner
    x0 = None
    if plan_x is not None:
        pos = watch.position_now()
        x0 = pos[0] if pos is not None and pos[1] else None
    # a frame that brings the axis nearer rest goes on the wall clock's
    # schedule whatever the drive's samples show, and the frames before it
    # that wait for those samples give way to it: a reader that lags
    # behind the drive must not hold the axis at speed (at --rtf 10 a
    # reader 0.1 s late would be a hold 1 s longer)
    n = len(frames)
    urgent = [k > 0 and slows(frames[k - 1][1], frames[k][1]) for k in range(n)]
    next_urgent = [n] * (n + 1)
    for k in range(n - 1, -1, -1):
        next_urgent[k] = k if urgent[k] else next_urgent[k + 1]
    try:
        k = 0
        while k < n:
            name, signals = frames[k]
            due = base + k * period - early
            jumped = False
            while True:
                # the wall clock at the drive's rate, never behind what the
                # drive's samples show (a drive that runs faster than it was
                # timed is followed), held back to at most DRIVE_AHEAD_MAX_S
                # ahead of them (a drive that runs late, a live SIL that
                # shifted its schedule, is fed at its own pace; the
                # telemetry's own latency does not delay the frames)
                wall = base + (time.perf_counter() - wall0) * args.clock_rate + lead
                shown = watch.drive_now()
                if shown is not None and shown > wall:
                    lead += shown - wall
                    wall = shown
                now = wall if shown is None else min(wall, shown + DRIVE_AHEAD_MAX_S)
                j = next_urgent[k]
                if k < j < n and x0 is not None and _came_as_far(watch, x0, plan_x[j],
                                                                 float(signals["Vd"])):
                    # as far as the plan at frame j: it goes now
                    info["ended_by_position"] = info.get("ended_by_position", 0) + 1
                    sooner = base + j * period - early - now     # than frame j's slot
                    entry["cut_s"] = entry.get("cut_s", 0.0) + max(sooner, 0.0)
                    early += sooner
                    jumped = True
                    break
                if now >= due - DRIVE_LEAD_S:
                    break
                if urgent[k] and wall >= due - DRIVE_LEAD_S:
                    # ahead of what the samples show: run.json counts them
                    info["ahead_of_samples"] = info.get("ahead_of_samples", 0) + 1
                    now = wall
                    break
                if j < n and wall >= base + j * period - early - DRIVE_LEAD_S:
                    break                          # frame j's turn: k..j-1 give way
                why = watch.trouble(link.proto, hb_s)
                if why is not None:
                    entry["status"] = f"stopped: {why}"
                    return why
                time.sleep(min((due - DRIVE_LEAD_S - now) / args.clock_rate, PACE_POLL_S))
            if jumped:
                k = next_urgent[k]
                continue
            j = next_urgent[k]
            if now < due - DRIVE_LEAD_S and j < n:
                info["skipped_slots"] = info.get("skipped_slots", 0) + (j - k)
                k = j
                continue
            if now - due > period:
                info["skipped_slots"] = info.get("skipped_slots", 0) + 1
                k += 1
                continue
            link.send(name, args.node, signals)
            info["frames"] = info.get("frames", 0) + 1
            if bar is not None:
                bar.update(1)
            link.check_bus()
            why = watch.trouble(link.proto, hb_s)
            if why is not None:
                entry["status"] = f"stopped: {why}"
                return why
            if stop_early is not None and stop_early(k):
                return None
            k += 1
    finally:
        if bar is not None:
            bar.close()
    return None


def _stream(args, link: Link, watch: _Watch, seg, lim, info: dict, entry: dict,
            label: str) -> str | None:
    """One velocity segment's set-points (``ident.profile``) as SetVelocity
    frames; why the run must stop, or None."""
    _, vd, acc = ident.profile([seg], lim, args.rate)
    frames = [("SetVelocity", {"Vd": float(a), "VdDot": float(b)}) for a, b in zip(vd, acc)]
    # the displacement the plan has made before each frame takes effect
    # (the drive holds each frame's v_d on its slope: a first-order hold)
    step = vd / args.rate + 0.5 * acc / args.rate ** 2
    plan_x = np.concatenate(([0.0], np.cumsum(step)[:-1]))
    why = _paced(args, link, watch, frames, info, entry, label, plan_x=plan_x)
    if why is None:
        # the last frame's v_d is 0: one more for the drive to take it
        link.send("SetVelocity", args.node, {"Vd": 0.0, "VdDot": 0.0})
    return why


#: SetForce at 0 N, at once
ZERO_FORCE = {"Force": 0.0, "ForceRate": 0.0}


def force_frames(f: np.ndarray, rate_hz: float) -> list:
    """SetForce frames for the forces f [N] due at rate_hz, the profile cut
    into its straight pieces: each frame of a piece asks for the piece's
    last force at the piece's rate [N/s] (the drive ramps its set-point
    there itself, at its own ticks: a frame that comes late or early
    changes nothing inside a ramp, and the watchdog is fed as before); a
    force that does not change, and the last, at once (rate 0)."""
    f = np.asarray(f, dtype=float)
    n = f.size
    if n == 0:
        return []
    slope = np.diff(f) * rate_hz
    # slopes that differ by float rounding only are one piece
    tol = 1e-9 * rate_hz * max(float(np.max(np.abs(f))), 1e-9)
    out = []
    k = 0
    while k < n - 1:
        j = k
        while j + 1 < n - 1 and abs(slope[j + 1] - slope[k]) <= tol:
            j += 1
        rate = abs(float(slope[k]))
        frame = ("SetForce", {"Force": float(f[j + 1]), "ForceRate": rate})
        out.extend([frame] * (j - k + 1))
        k = j + 1
    out.append(("SetForce", {"Force": float(f[-1]), "ForceRate": 0.0}))
    return out


def _rest(args, link: Link, watch: _Watch, info: dict, entry: dict,
          label: str) -> str | None:
    """0 N on the drive's deadlines until the axis is at rest (REST_M over
    REST_WINDOW_S), at most REST_MAX_S; entry["rest"] says how long it took
    or that it did not come to rest.  Returns why the run must stop, or None."""
    seen: list[tuple[float, float]] = []         # (drive clock [s], x [m])
    state = {"still": False}

    def still(_k: int) -> bool:
        now = watch.drive_now()
        with watch.lock:
            pos = watch.position
        if now is None or pos is None:
            return False
        seen.append((now, pos[0]))
        while len(seen) > 1 and now - seen[1][0] >= REST_WINDOW_S:
            del seen[0]
        xs = [x for _, x in seen]
        state["still"] = (now - seen[0][0] >= REST_WINDOW_S
                          and max(xs) - min(xs) <= REST_M)
        return state["still"]

    t0 = watch.drive_now()
    n = max(1, int(REST_MAX_S * args.rate))
    why = _paced(args, link, watch, [("SetForce", ZERO_FORCE)] * n, info, entry,
                 label + " (to rest)", stop_early=still)
    if why is not None:
        return why
    t1 = watch.drive_now()
    took = (t1 - t0) if t0 is not None and t1 is not None else math.nan
    if state["still"]:
        entry["rest"] = f"at rest after {took:.3g} s"
    else:
        moved = (max(x for _, x in seen) - min(x for _, x in seen)) if seen else math.nan
        entry["rest"] = (f"not at rest after {REST_MAX_S:g} s (moved {moved:.3g} m over the "
                         f"last {REST_WINDOW_S:g} s); started anyway")
        info["not_at_rest"] = info.get("not_at_rest", 0) + 1
    return None


def _stream_force(args, link: Link, watch: _Watch, seg, fc_n: float, info: dict,
                  entry: dict, label: str) -> str | None:
    """One force segment's SetForce frames, for the fitted f_m; at the
    first sign of sliding (a travel of BREAKAWAY_M, or BREAKAWAY_V) the
    force ramps back to 0 over BREAKAWAY_RAMP_S and the segment ends.  A
    break-away segment slides by design: at a speed above BREAKAWAY_SLIP_V
    the force drops to 0 at once (friction stops the axis) and stays there
    BREAKAWAY_REST_S; so does a creep ramp (``ident.force_profile``, from
    the onset of the slowest break-away ramp that way, skipped without
    one).  Returns why the run must stop, or None."""
    breakaway = seg.kind in ident.SLIDING_KINDS
    onset = None
    if seg.kind == "creep":
        # from the onset of the slowest break-away ramp that slid that way
        # (a fast ramp on soft bristles "slides" at the speed of their
        # elastic deflection, long before the break-away)
        same = [(d, abs(q)) for d, q in info.get("onsets_n", []) if q * seg.value > 0]
        if not same:
            entry["status"] = "skipped: no break-away ramp slid that way"
            return None
        onset = math.copysign(max(same)[1], seg.value)
    f = ident.force_profile(seg, fc_n, args.rate, args.force_max, onset_n=onset)
    with watch.lock:
        x0 = watch.position[0] if watch.position is not None else 0.0
    state = {"last": 0.0, "slid": False}

    def slid(k: int) -> bool:
        state["last"] = float(f[k])
        with watch.lock:
            v = watch.v
            x = watch.position[0] if watch.position is not None else x0
        if breakaway:
            state["slid"] = abs(v) > BREAKAWAY_SLIP_V
        else:
            state["slid"] = abs(v) > BREAKAWAY_V or abs(x - x0) > BREAKAWAY_M
        return state["slid"]

    why = _paced(args, link, watch, force_frames(f, args.rate), info, entry, label,
                 stop_early=slid)
    if why is not None:
        return why
    if state["slid"] and breakaway:
        entry["status"] = f"done: slid at {state['last']:.4g} N"
        if seg.kind == "breakaway":
            info.setdefault("onsets_n", []).append((seg.duration_s, state["last"]))
        rest = [("SetForce", ZERO_FORCE)] * max(1, int(BREAKAWAY_REST_S * args.rate))
        return _paced(args, link, watch, rest, info, entry, label + " (at rest)")
    if seg.kind == "creep":
        entry["status"] = f"done: no sliding up to {float(np.max(np.abs(f))):.4g} N"
        return None
    if breakaway:
        entry["status"] = (f"done: no sliding up to {state['last']:.4g} N (the cap: "
                           f"{ident.BREAKAWAY_CAP_FC:g} f_m, {ident.BREAKAWAY_CAP_FMAX:g} "
                           f"force_max)")
    if state["slid"]:
        entry["status"] = f"break-away at {state['last']:.4g} N: ended early"
        n_down = max(1, int(BREAKAWAY_RAMP_S * args.rate))
        down = force_frames(np.array([state["last"] * (1.0 - j / n_down)
                                      for j in range(1, n_down + 1)]), args.rate)
        return _paced(args, link, watch, down, info, entry, label + " (back to 0)")
    link.send("SetForce", args.node, ZERO_FORCE)
    return None


def _static_fc(watch: _Watch, settle_m: float) -> float:
    """f_m from the holds streamed so far (the force segments' scale), by
    the fit ``fit`` makes of the log (``ident_fit.static_map``)."""
    holds = [h for h in ident_fit.find_holds(watch.series_of(), settle_m) if h.used]
    try:
        return float(ident_fit.static_map(holds).value["fc"])
    except BadInput as exc:
        raise BadInput(f"{len(holds)} steady holds: {exc.message}") from None


#: the mass probe: tries at most, two estimates agreeing within this
#: fraction end it, and a probe the axis did not slide in raises the model
#: mass by this factor
PROBE_TRIES = 5
PROBE_AGREE = 0.2
PROBE_RAISE = 4.0
#: the model masses the probe may set [kg]
PROBE_M_RANGE = (0.1, 1000.0)


def model_for_mass(m_kg: float, dt_s: float, v_max: float) -> dict:
    """The model mass and the observer and adaptation gains that go with
    it (epac-gains design for the mass, the paper's friction: the drive
    validates its adaptive modes' stability whatever the mode): the
    parameters a run writes to give its PI loop the axis's mass."""
    from . import gains_design
    d = gains_design.design(gains_design.build_parser().parse_args(
        ["--m", f"{m_kg:.6g}", "--dt", f"{dt_s:.9g}", "--v-max", f"{v_max:.6g}"]))
    if not d.fw.ok:
        raise ToolError(EXIT_DRIVE, f"no gains the firmware accepts for a model mass of "
                                    f"{m_kg:.4g} kg: {d.fw.bad}: {d.fw.message}")
    vals = d.values()
    return {k: vals[k] for k in ("m", "l1", "l2", "ko", "gamma")}


def _probe(args, link: Link, watch: _Watch, seg, lim, info: dict, entry: dict,
           label: str, saved: dict) -> tuple[str | None, float, float]:
    """The mass probe (``ident.probe_segment``), repeated with the PI loop's
    model mass set to the estimate so far (the estimates' inverse-variance
    mean; raised by PROBE_RAISE after a probe the axis did not slide in)
    until the model mass and the estimate agree within PROBE_AGREE.
    Leaves the drive enabled in the PI mode with that mass as its model
    mass (info['probe'], info['model_m']).  Returns (why the run must stop
    or None, the mass [kg], the friction the probes met, their median [N])."""
    node = args.node
    m_model = args.m_guess
    tries: list = []
    info["probe"] = tries
    good: list = []                            # (m, se)
    frictions: list = []
    friction = 0.0
    dt = info["drive_clock"]["dt_s"]
    for k in range(PROBE_TRIES):
        m_model = min(max(m_model, PROBE_M_RANGE[0]), PROBE_M_RANGE[1])
        command_and_confirm(link, node, "disable", args.timeout + 2.0)
        _save_then_write(link, node, model_for_mass(m_model, dt, lim.v_max_m_per_s), saved,
                         args.timeout)
        _enable(args, link, watch)
        with watch.lock:
            i0 = len(watch.cols["tA"])
        why = _stream(args, link, watch, seg, lim, info, entry,
                      f"{label} (model {m_model:.3g} kg)")
        if why is not None:
            return why, m_model, friction

        def weigh(i0=i0):
            time.sleep(0.1 / args.clock_rate)    # the last samples in
            s = watch.series_of()
            return ident_fit.probe_mass(s, float(s["tA"][min(i0, s["tA"].size - 1)]),
                                        float(s["tA"][-1]), seg.value)

        fit = _holding(args, link, weigh)
        tries.append({"model_m": m_model, "m": None if math.isnan(fit.m) else fit.m,
                      "m_se": None if math.isnan(fit.m_se) else fit.m_se,
                      "samples": fit.samples, "why": fit.why})
        if math.isnan(fit.m):
            m_model *= PROBE_RAISE
            continue
        frictions.append(fit.friction_n)
        # the probes' median: one at a model mass far off saturates and
        # leaves its offset in the friction
        friction = float(np.median([q for q in frictions if math.isfinite(q)] or [0.0]))
        good.append((fit.m, max(fit.m_se, 1e-3 * fit.m)))
        w = np.array([1.0 / q[1] ** 2 for q in good])
        m_mean = float(np.sum(w * np.array([q[0] for q in good])) / np.sum(w))
        agree = abs(m_mean / m_model - 1.0) <= PROBE_AGREE and len(good) >= 2
        m_model = m_mean
        if agree:
            break
    else:
        entry["status"] = (f"done: the estimates did not settle in {PROBE_TRIES} probes; the "
                           f"model mass is their mean, {m_model:.4g} kg")
    info["model_m"] = m_model
    return None, m_model, friction


def _after_probe(args, link: Link, watch: _Watch, lim, m: float, friction: float,
                 info: dict, saved: dict):
    """The limits of the rest of the plan once the mass is known: the
    acceleration no more than half the force the friction leaves gives the
    mass (a loop that saturates overshoots, and the travel is short);
    written to the drive with the model mass, then Enable again."""
    a = run_acceleration(lim, m, friction)
    info["a_run_m_per_s2"] = a
    command_and_confirm(link, args.node, "disable", args.timeout + 2.0)
    values = model_for_mass(m, info["drive_clock"]["dt_s"], lim.v_max_m_per_s)
    values["a_max"] = a
    _save_then_write(link, args.node, values, saved, args.timeout)
    _enable(args, link, watch)
    return dataclasses.replace(lim, a_max_m_per_s2=a)


def run_acceleration(lim, m: float, friction: float) -> float:
    """The acceleration [m/s^2] of the plan after the probe: half the force
    that AFTER_PROBE_FRICTION times the friction leaves gives the mass m
    [kg], at most lim's a_max, at least A_RUN_MIN (also when no force is
    left over)."""
    spare = lim.force_max_n - AFTER_PROBE_FRICTION * friction
    a = min(lim.a_max_m_per_s2, 0.5 * spare / m) if spare > 0.0 else A_RUN_MIN
    return max(a, A_RUN_MIN)


#: the friction the rest of the plan allows for, in multiples of the
#: probes' (the Stribeck peak is above the sliding level)
AFTER_PROBE_FRICTION = 2.0
#: the least acceleration a plan runs at [m/s^2]
A_RUN_MIN = 0.05


def _holding(args, link: Link, fn, hold: str = "SetVelocity",
             hold_signals: dict | None = None):
    """fn() computed while the drive is fed a zero set-point on its
    deadlines (the watchdog must not starve while the tool thinks): fn runs
    in a thread, its result returned or its exception raised."""
    zero = hold_signals if hold_signals is not None else {"Vd": 0.0, "VdDot": 0.0}
    box: dict = {}

    def work():
        try:
            box["value"] = fn()
        except BaseException as exc:          # handed to the caller
            box["error"] = exc

    th = threading.Thread(target=work, daemon=True)
    th.start()
    period = 1.0 / (args.rate * args.clock_rate)
    while th.is_alive():
        link.send(hold, args.node, zero)
        th.join(period)
    if "error" in box:
        raise box["error"]
    return box["value"]


def _move_to(args, link: Link, watch: _Watch, seg, lim, info: dict, entry: dict,
             label: str) -> str | None:
    """A move (PI mode) to where seg starts when the axis is further off
    than DRIFT_M; why the run must stop, or None."""
    pos = watch.position_now()
    x = pos[0] if pos is not None else seg.x_start_m
    if abs(x - seg.x_start_m) <= DRIFT_M:
        return None
    info["moves"] = info.get("moves", 0) + 1
    return _stream(args, link, watch, ident.move_segment(x, seg.x_start_m, lim), lim, info,
                   entry, f"{label} {seg.x_start_m - x:+.3g} m")


def _has_force_mode(link: Link) -> bool:
    """The DBC in use has the force mode's frame and mode value."""
    try:
        link.proto.db.get_message_by_name("SetForce")
    except KeyError:
        return False
    return "force" in MODE_NAMES.values()


def _to_mode(args, link: Link, watch: _Watch, mode: str) -> None:
    """Disable (a controlled stop), write the mode, Enable holding its zero
    set-point (SetForce 0 in the force mode, else SetVelocity 0)."""
    node = args.node
    command_and_confirm(link, node, "disable", args.timeout + 2.0)
    param_access(link, node, link.proto.param_ids["mode"], float(MODE_CODES[mode]),
                 args.timeout)
    if mode == "force":
        _enable(args, link, watch, "SetForce", ZERO_FORCE)
    else:
        _enable(args, link, watch)


def _to_force_mode(args, link: Link, watch: _Watch) -> None:
    """From the PI mode, enabled, to the force mode, enabled, at f_d = 0
    (``_to_mode``), then FORCE_SETTLE_S more at 0 N on deadlines."""
    node = args.node
    _to_mode(args, link, watch, "force")
    t0 = time.perf_counter()
    wall_rate = args.rate * args.clock_rate
    for k in range(int(FORCE_SETTLE_S * args.rate)):
        time.sleep(max(0.0, t0 + k / wall_rate - time.perf_counter()))
        link.send("SetForce", node, ZERO_FORCE)


def _stream_segments(args, link: Link, watch: _Watch, segs, lim, info: dict,
                     saved: dict) -> str | None:
    """The plan segment by segment, each from where it should start: a
    move there first when the axis has drifted more than DRIFT_M; the force
    segments last, in the force mode, scaled by the f_m the holds gave.
    Returns why the run stopped early, or None."""
    info["segments"] = []
    fc_n: float | None = None
    in_force = mode_force_left = False
    i = -1
    while i + 1 < len(segs):
        i += 1
        s = segs[i]
        entry = {"index": i, "kind": s.kind, "value": s.value, "status": "running"}
        info["segments"].append(entry)
        label = f"{i + 1}/{len(segs)} {s.kind} {s.value:+.3g}"
        if s.kind == "probe":
            why, m, friction = _probe(args, link, watch, s, lim, info, entry, label, saved)
            if why is not None:
                return why
            if entry["status"] == "running":
                entry["status"] = "done"
            lim = _after_probe(args, link, watch, lim, m, friction, info, saved)
            # the rest of the plan for the limits the mass gives
            try:
                rest = [q for q in ident.make_plan(lim) if q.kind != "probe"]
            except BadInput as exc:
                entry["status"] = f"done; no plan for the limits it gives: {exc.message}"
                return f"no plan at a_max {lim.a_max_m_per_s2:.3g} m/s^2: {exc.message}"
            segs = list(segs[:i + 1]) + rest
            info["plan_s"] = sum(q.duration_s for q in segs)
            info["plan_after_probe"] = len(segs) - i - 1
            continue
        if s.kind in ident.FORCE_KINDS:
            if not _has_force_mode(link):
                entry["status"] = ("skipped: the drive's protocol (its DBC) has no force "
                                   "set-point mode (SetForce, mode force)")
                continue
            if fc_n is None:
                try:
                    fc_n = _holding(args, link, lambda: _static_fc(watch, lim.settle_m))
                except BadInput as exc:
                    entry["status"] = f"skipped: no f_m to scale it ({exc.message})"
                    continue
                if not (math.isfinite(fc_n) and fc_n > 0.0):
                    entry["status"] = (f"skipped: the holds give f_m = {fc_n:.4g} N, no "
                                       f"force to scale it by")
                    fc_n = None
                    continue
                info["fc_for_force_n"] = fc_n
            if not in_force:
                # back to where the force segments stand, in the PI mode
                if mode_force_left:
                    _to_mode(args, link, watch, "pi")
                why = _move_to(args, link, watch, s, lim, info, entry,
                               f"{i + 1}/{len(segs)} move")
                if why is not None:
                    return why
                _to_force_mode(args, link, watch)
                in_force = True
            why = _rest(args, link, watch, info, entry, label)
            if why is not None:
                return why
            why = _stream_force(args, link, watch, s, fc_n, info, entry, label)
            if why is not None:
                return why
            if entry["status"] == "running":
                entry["status"] = "done"
            with watch.lock:
                x = watch.position[0] if watch.position is not None else s.x_start_m
            if abs(x - s.x_start_m) > DRIFT_M:
                # slid (a break-away): the next force segment starts where
                # the plan says, reached in the PI mode
                in_force, mode_force_left = False, True
            continue
        why = _move_to(args, link, watch, s, lim, info, entry, f"{i + 1}/{len(segs)} move")
        if why is not None:
            return why
        why = _stream(args, link, watch, s, lim, info, entry, label)
        if why is not None:
            return why
        entry["status"] = "done"
    return None


def _enable(args, link: Link, watch: _Watch, hold: str = "SetVelocity",
            hold_signals: dict | None = None) -> None:
    """Enable, holding a zero set-point (SetVelocity, or SetForce in the
    force mode) until a heartbeat shows OperationEnabled (the watchdog must
    not starve meanwhile)."""
    proto, node = link.proto, args.node
    zero = hold_signals if hold_signals is not None else {"Vd": 0.0, "VdDot": 0.0}
    mark = link.mark()
    link.send(hold, node, zero)
    link.send("Command", node, {"Command": proto.command_code("Enable")})
    give_up = time.monotonic() + args.timeout
    while time.monotonic() < give_up:
        hb = link.wait_for(lambda d: d.name == "Heartbeat" and d.node == node
                           and d.signals["State"] != STATE_DISABLED,
                           1.0 / (args.rate * args.clock_rate), after=mark)
        if hb is not None:
            if hb.signals["State"] == STATE_ENABLED:
                return
            raise ToolError(EXIT_DRIVE, f"node {node} refused Enable: state "
                                        f"{describe_state(proto, hb)}")
        link.send(hold, node, zero)
    raise ToolError(EXIT_SILENT, f"node {node}: no heartbeat showed OperationEnabled within "
                                 f"{args.timeout:g} s of Enable")


def _read(link: Link, node: int, name: str, timeout: float) -> float:
    return float(param_access(link, node, link.proto.param_ids[name], None,
                              timeout).signals["Value"])


def _drive_clock(args, link: Link, watch: _Watch, info: dict) -> dict:
    """The drive's clock against the wall clock (args.clock_rate, measured
    from the heartbeats when 'auto'), its heartbeat period and telemetry
    sample period; what the run sets on the drive for it: telemetry_hz
    (at most TELEMETRY_WALL_HZ in wall time) and, on a fast clock, the
    watchdog widened by the clock's rate."""
    node = args.node
    hb_ms = _read(link, node, "heartbeat_ms", args.timeout)
    dt = _read(link, node, "dt", args.timeout)
    watchdog_ms = _read(link, node, "watchdog_ms", args.timeout)
    if args.clock_rate == "auto":
        since = time.monotonic()
        give_up = since + max(args.timeout, 1.0) + 2.0 * CLOCK_MEASURE_HEARTBEATS * hb_ms / 1e3
        while True:
            rate, n = watch.timed_rate(hb_ms / 1e3, since)
            if (n > CLOCK_MEASURE_HEARTBEATS and time.monotonic() - since >= CLOCK_MEASURE_S) \
                    or time.monotonic() > give_up:
                break
            time.sleep(0.02)
        if not math.isfinite(rate):
            raise ToolError(EXIT_SILENT, f"node {node}: too few heartbeats ({n}) in "
                                         f"{time.monotonic() - since:.1f} s to time its clock")
        # a drive's own clock is the wall clock, within the heartbeats' jitter
        rate = 1.0 if abs(rate - 1.0) < 0.1 else rate
    else:
        rate = float(args.clock_rate)
    args.clock_rate = rate
    args.heartbeat_ms = hb_ms
    # a whole number of control ticks a sample (as the drive decimates)
    ticks = max(math.ceil(1.0 / (min(args.telemetry_hz, TELEMETRY_WALL_HZ / rate) * dt)
                          - 1e-6), 1)
    hz = 1.0 / (ticks * dt)
    with watch.lock:
        watch.sample_period_s = ticks * dt
        watch.clock_rate = rate
    info["drive_clock"] = {"rate": rate, "heartbeat_ms": hb_ms, "dt_s": dt,
                           "telemetry_hz": hz}
    values = {"telemetry_hz": hz}
    if rate > CLOCK_FAST and watchdog_ms > 0.0:
        values["watchdog_ms"] = float(min(round(WATCHDOG_WIDEN * watchdog_ms * rate), 60000))
    if rate != 1.0 and not args.quiet:
        print(f"{PROG}: node {node}'s clock runs {rate:.3g} times the wall clock: the run "
              f"paces its frames on it" + (f", and widens the watchdog to "
                                           f"{values['watchdog_ms']:g} ms of its time"
                                           if "watchdog_ms" in values else ""))
    return values


def run(args: argparse.Namespace) -> int:
    """epac-ident run (the options: ident.build_parser)."""
    lim = ident.limits_from_args(args)
    lo, hi = lim.x_min_m, lim.x_max_m
    segs = ident.make_plan(lim)
    if not (math.isfinite(args.rate) and 10.0 <= args.rate <= 1000.0):
        raise BadInput("--rate must be in [10, 1000] Hz")
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    args.log = str(out / "ident.log")
    node = args.node
    info: dict = {"node": node, "travel_m": [lo, hi], "force_max_n": args.force_max,
                  "v_max_m_per_s": args.v_max, "a_max_m_per_s2": args.a_max,
                  "plan_s": sum(s.duration_s for s in segs), "log": args.log}
    code = EXIT_OK
    error: ToolError | None = None
    link = open_link(args)
    watch = _Watch(node)
    link.handlers.append(watch)
    saved: dict = {}
    try:
        with _sigterm_as_interrupt():
            try:
                _require_disabled(link, node, wait_alive(link, node, args.timeout))
                info["drive"] = _require_protocol(link, node, args.timeout)
                run_values = _drive_clock(args, link, watch, info)
                mode_pi = next(k for k, v in MODE_NAMES.items() if v == "pi")
                saved = _set_params(link, node, dict({
                    "mode": mode_pi, "force_max": args.force_max, "v_max": args.v_max,
                    "a_max": args.a_max, "pos_min": lo, "pos_max": hi}, **run_values),
                    args.timeout)
                x0 = _position(watch, node, args.timeout)
                if not lo <= x0 <= hi:
                    raise ToolError(EXIT_DRIVE, f"node {node} stands at {x0:.6g} m, outside "
                                                f"--travel {lo:g}:{hi:g}")
                centre = segs[0].x_start_m
                if abs(centre - x0) > 1e-4:        # the plan starts at the centre
                    segs = [ident.move_segment(x0, centre, lim)] + segs
                info["x_start_m"] = x0
                _enable(args, link, watch)
                axis_t0 = watch.drive_now()
                try:
                    why = _stream_segments(args, link, watch, segs, lim, info, saved)
                finally:
                    axis_t1 = watch.drive_now()
                    if axis_t0 is not None and axis_t1 is not None:
                        # the axis time the run took, on the drive's clock:
                        # the plan with its moves, mode changes and rests
                        info["axis_s"] = axis_t1 - axis_t0
                info["stop_reason"] = why or "plan done"
                if why is not None:
                    code = EXIT_DRIVE
            except KeyboardInterrupt:
                info["stop_reason"] = "interrupted"
                code = EXIT_INTERRUPTED
                for entry in info.get("segments", []):
                    if entry["status"] == "running":
                        entry["status"] = "interrupted"
            except ToolError as exc:
                info["stop_reason"] = f"error: {exc.message}"
                error = exc
            # the stop: Disable (a controlled stop within the force limit)
            # unless the drive already stopped itself (Fault, QuickStop)
            try:
                hb = link.last_heartbeat.get(node)
                if hb is not None and hb.signals["State"] not in (STATE_DISABLED, STATE_FAULT,
                                                                   STATE_QUICKSTOP):
                    stop_s = args.timeout + 2.0 * args.v_max * 1.0 / max(args.a_max, 1e-3)
                    command_and_confirm(link, node, "disable", stop_s)
            except ToolError as exc:
                info["stop_error"] = exc.message
            except KeyboardInterrupt:
                code = EXIT_INTERRUPTED
            try:
                hb = link.wait_for(lambda d: d.name == "Heartbeat" and d.node == node,
                                   args.timeout, after=link.mark())
                if saved and hb is not None and hb.signals["State"] in (STATE_FAULT,
                                                                         STATE_QUICKSTOP):
                    # a drive in Fault takes no ParamWrite, and clearing its
                    # fault is the user's call: what to write back goes into a
                    # file
                    info["restore_failed"] = [f"the drive is in "
                                              f"{describe_state(link.proto, hb)}"]
                elif saved:
                    failed = _restore(link, node, saved, args.timeout)
                    info["restored"] = ([] if any(f.startswith("*:") for f in failed) else
                                        sorted(set(saved) - {f.split(":")[0] for f in failed}))
                    if failed:
                        info["restore_failed"] = failed
            except ToolError as exc:
                # the bus is gone: nothing can be written back, and the file
                # says what to
                info.setdefault("stop_error", exc.message)
                if saved:
                    info["restore_failed"] = [f"no bus: {exc.message}"]
            if info.get("restore_failed"):
                restore = out / "restore.txt"
                restore.write_text("# what epac-ident run changed, as it was before\n"
                                   + "".join(f"param-write {k} {v!r}\n"
                                             for k, v in saved.items()))
                info["restore_file"] = str(restore)
    finally:
        link.close()
    # the fit of whatever the log holds
    try:
        doc, figs = ident_fit.fit_log(Path(args.log), load_dbc(args.dbc), node=node,
                                      settle_m=args.settle)
        doc["run"] = info
        ident_fit.write_json(doc, out / "ident.json")
        ident_fit.plot_stribeck(figs, out / "stribeck.png")
        drawn = ident_fit.plot_presliding(figs, out / "presliding.png", out / "oe.png")
        info["fit"] = "ok" if doc["model_class_ok"] else "model class not ok"
        print(f"{PROG}: {info['stop_reason']}; fitted {doc['holds_used']} holds, "
              f"wrote {out / 'ident.json'}")
        ident.report_fit(doc, out, drawn)
        if code == EXIT_OK and error is None and not doc["model_class_ok"]:
            code = EXIT_CHECK_FAILED
    except (BadInput, ValueError, np.linalg.LinAlgError) as exc:
        # whatever the log holds, run.json says how the run ended
        info["fit"] = f"not fitted: {getattr(exc, 'message', str(exc))}"
        print(f"{PROG}: {info['stop_reason']}; {info['fit']}", file=sys.stderr)
        if code == EXIT_OK and error is None:
            code = EXIT_CHECK_FAILED
    tmp = out / "run.json.tmp"
    tmp.write_text(json.dumps(info, indent=2) + "\n")
    tmp.replace(out / "run.json")
    for s in info.get("segments", []):
        if s["status"] != "done":
            print(f"  segment {s['index'] + 1} ({s['kind']} {s['value']:+.4g}): {s['status']}")
    if info.get("restore_failed"):
        print(f"{PROG}: the parameters the run changed are not restored ("
              + "; ".join(info["restore_failed"]) + f"); to restore them: epac-master clear "
              f"--node {node}, then epac-master param apply {info['restore_file']} "
              f"--node {node}", file=sys.stderr)
    if error is not None:
        raise error
    return code


def _clock_rate(text: str):
    if text == "auto":
        return text
    try:
        x = float(text)
    except ValueError:
        x = math.nan
    if not (math.isfinite(x) and 1e-3 <= x <= 1e3):
        raise argparse.ArgumentTypeError(f"{text!r}: 'auto' or a rate in [0.001, 1000]")
    return x


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``run``: the plan's, the bus's (epac-master's), the output."""
    import can.cli
    from .master import node_id
    p.add_argument("--node", type=node_id, default=1, metavar="N", help="drive node id (1)")
    ident.add_plan_arguments(p)
    p.add_argument("--rate", type=float, default=100.0,
                   help="SetVelocity frames per second [Hz] (100; the drive interpolates)")
    p.add_argument("--telemetry-hz", type=float, default=500.0,
                   help="the drive's telemetry rate during the run [Hz] (500)")
    p.add_argument("--m-guess", type=float, default=0.5, metavar="KG",
                   help="the model mass the first mass probe assumes [kg] (0.5; keep it "
                        "at or below the axis's: the PI loop's gains are per kg of it, and "
                        "a loop tuned for a heavier axis may be unstable)")
    p.add_argument("-o", "--out", type=Path, required=True,
                   help="folder for ident.log, ident.json, stribeck.png, run.json")
    p.add_argument("--timeout", type=float, default=1.0,
                   help="how long to wait for a heartbeat or an answer [s] (1)")
    p.add_argument("--clock-rate", type=_clock_rate, default="auto", metavar="X|auto",
                   help="how fast the drive's clock runs against the wall clock (auto: "
                        "timed from its heartbeats; a SIL's --rtf); the run paces its "
                        "frames on the drive's clock")
    p.add_argument("--dbc", default=None, help="the DBC (default: the repository's)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bars")
    can.cli.add_bus_arguments(p)


__all__ = ["run", "add_arguments", "EXIT_BAD_INPUT"]
