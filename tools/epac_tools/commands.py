"""epac-master's commands: the shared steps (heartbeat, state changes,
parameter access) and one ``cmd_*`` function per sub-command (run, enable /
disable / estop / clear, param, version, monitor).

Each ``cmd_*(args, link)`` returns the exit status or raises ToolError with
the code and message (errors.py lists the codes); ``master.py`` parses the
options and opens the link.
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import json
import math
import queue
import signal
import sys
import threading
import time
from typing import Callable

from .errors import (EXIT_BAD_INPUT, EXIT_BUS, EXIT_CHECK_FAILED, EXIT_DRIVE,
                     EXIT_INTERRUPTED, EXIT_OK, EXIT_PARAM, EXIT_SILENT, BadInput,
                     ToolError)
from .link import PROG, Link
from .model import SPEC_BY_NAME, format_value
from . import paramtree
from .paths import numbered_lines
from .protocol import (BROADCAST_NODE, DEVICE_TYPE_EPAC, MODE_CODES, MODE_NAMES, SAMPLE_NAMES,
                       STATE_DISABLED, STATE_ENABLED, STATE_FAULT, STATE_QUICKSTOP,
                       STATE_STOPPING,
                       TELEMETRY_D, Decoded, Protocol, ProtocolError)
from .runstats import Pacing, RunStats, _counts, format_summary, run_summary
from .scenario import ScenarioError, parse_scenario
from .seq import SeqTracker

#: Units of the drive-only parameters (the model's come from model.py), as
#: firmware/src/epac_param_table.c gives them ("" for its "-").
EXTRA_UNITS = {"alpha_hat0": "1", "dt": "s", "force_max": "N", "mode": "",
               "ko_sign": "", "v_max": "m/s",
               "rob_vel_avg": "", "rob_lo": "1/s", "rob_gm": "1/(N*m)",
               "rob_gsigma0": "1/(N*m)", "rob_gfc": "1/(N*m)", "rob_gsigma1": "1/(N*m)",
               "rob_gsigma2": "1/(N*m)", "rob_pmin": "", "rob_pmax": "", "rob_von": "m/s",
               "ki": "1/s^2",
               "watchdog_ms": "ms", "telemetry_hz": "Hz",
               "heartbeat_ms": "ms", "node_id": "",
               "a_max": "m/s^2", "stop_cat": "", "pos_min": "m", "pos_max": "m",
               "enc_res": "m/count", "enc_dir": "", "amp_n_per_v": "N/V",
               "amp_offset_v": "V", "enable_active_high": ""}


FLAG_SIGNALS = ("FlagRxRejected", "FlagTxOverflow", "FlagSaturated",
                "FlagAdaptFrozen", "FlagWatchdogOn", "FlagParamRefused",
                "FlagPortAlarm", "FlagParamStoreBad")


def param_unit(name: str) -> str:
    if name in SPEC_BY_NAME:
        unit = SPEC_BY_NAME[name].unit
        return "" if unit == "1" else unit
    unit = EXTRA_UNITS.get(name, "")
    return "" if unit == "1" else unit


# ---------------------------------------------------------------------------
# Shared steps: heartbeat, state changes, parameters

def describe_state(proto: Protocol, hb: Decoded) -> str:
    s = hb.signals
    text = proto.state_name(s["State"])
    if s["FaultCode"]:
        text += f" (fault {proto.fault_name(s['FaultCode'])})"
    return text


def way_out(state: int, node: int) -> str:
    """The command that gets a drive out of ``state`` (for every refusal
    that a state explains)."""
    if state in (STATE_FAULT, STATE_QUICKSTOP):
        return f"clear it first ({PROG} clear --node {node})"
    if state == STATE_ENABLED:
        return f"disable it first ({PROG} disable --node {node})"
    if state == STATE_STOPPING:
        return ("it is stopping: wait for SwitchOnDisabled (or Fault, then "
                f"{PROG} clear --node {node})")
    return f"it is disabled: {PROG} enable --node {node}, or {PROG} run --node {node}"


def wait_alive(link: Link, node: int, timeout: float) -> Decoded:
    """The node's next heartbeat, or ToolError(EXIT_SILENT)."""
    hb = link.wait_for(lambda d: d.name == "Heartbeat" and d.node == node,
                       timeout)
    if hb is None:
        raise ToolError(EXIT_SILENT, f"node {node} is silent: no heartbeat "
                                     f"within {timeout:g} s on {link.where}")
    return hb


def discover_nodes(link: Link, timeout: float, listen_s: float) -> set[int]:
    """Nodes heard (heartbeats) within ``listen_s`` (up to ``timeout`` for
    the first one). ToolError(EXIT_SILENT) when none."""
    first = link.wait_for(lambda d: d.name == "Heartbeat", timeout)
    if first is None:
        raise ToolError(EXIT_SILENT, f"no node answers: no heartbeat within "
                                     f"{timeout:g} s on {link.where}")
    time.sleep(listen_s)
    with link._cond:
        return set(link.last_heartbeat)


#: What each state command should lead to: command name, accepted states.
COMMANDS = {
    "enable": ("Enable", (STATE_ENABLED,)),
    "disable": ("Disable", (STATE_DISABLED,)),
    "estop": ("EmergencyStop", (STATE_QUICKSTOP, STATE_FAULT)),
    "clear": ("ClearFault", (STATE_DISABLED,)),
}


def command_and_confirm(link: Link, node: int, what: str, timeout: float,
                        before: Callable[[], None] | None = None) -> Decoded:
    """Send Command ``what`` to ``node`` and wait for a heartbeat in one of
    the accepted states. A heartbeat in Fault/QuickStop that is not accepted
    ends the wait at once. ToolError(EXIT_DRIVE) when refused,
    ToolError(EXIT_SILENT) when no heartbeat came at all."""
    cmd, accepted = COMMANDS[what]
    mark = link.mark()
    link.send("Command", node, {"Command": link.proto.command_code(cmd)})
    if before is not None:
        before()
    last: list[Decoded] = []

    # a heartbeat in Fault/QuickStop ends the wait, but not for ClearFault,
    # whose first heartbeats may still show the state it starts from
    final = () if what == "clear" else (STATE_FAULT, STATE_QUICKSTOP)

    def done(d: Decoded) -> bool:
        if d.name != "Heartbeat" or d.node != node:
            return False
        last[:] = [d]
        st = d.signals["State"]
        return st in accepted or st in final

    hb = link.wait_for(done, timeout, after=mark)
    if hb is not None and hb.signals["State"] in accepted:
        return hb
    if hb is None and not last:
        raise ToolError(EXIT_SILENT, f"node {node} is silent: no heartbeat "
                                     f"within {timeout:g} s after {cmd} on "
                                     f"{link.where}")
    hb = hb or last[0]
    st = hb.signals["State"]
    if what == "clear" and st in (STATE_FAULT, STATE_QUICKSTOP):
        raise ToolError(EXIT_DRIVE, f"node {node} refused {cmd}: state still "
                                    f"{describe_state(link.proto, hb)} after {timeout:g} s: "
                                    "its cause may persist; "
                                    f"{PROG} monitor --node {node} shows the drive's state")
    raise ToolError(EXIT_DRIVE, f"node {node} refused {cmd}: state "
                                f"{describe_state(link.proto, hb)}; {way_out(st, node)}")


def param_access(link: Link, node: int, pid: int, value: float | None,
                 timeout: float) -> Decoded:
    """ParamRead (value None) or ParamWrite; the matching ParamResponse.

    ToolError(EXIT_SILENT) without an answer, ToolError(EXIT_PARAM) with a
    status other than Ok (the message names it)."""
    proto = link.proto
    op = 0 if value is None else 1
    name = "ParamRead" if op == 0 else "ParamWrite"
    mark = link.mark()
    try:
        if op == 0:
            link.send(name, node, {"ParamId": pid})
        else:
            link.send(name, node, {"ParamId": pid, "Value": value})
    except ProtocolError as exc:
        raise ToolError(EXIT_BAD_INPUT, str(exc)) from None
    resp = link.wait_for(
        lambda d: (d.name == "ParamResponse" and d.node == node
                   and d.signals["ParamId"] == pid and d.signals["Op"] == op),
        timeout, after=mark)
    label = proto.param_label(pid)
    if resp is None:
        raise ToolError(EXIT_SILENT, f"node {node} did not answer {name} "
                                     f"{label} within {timeout:g} s on "
                                     f"{link.where}")
    status = resp.signals["Status"]
    if status != 0:
        what = f"{label} = {format_value(value)}" if op else label
        hint = ""
        if proto.status_name(status) == "RefusedInState":
            hb = link.last_heartbeat.get(node)
            state = hb.signals["State"] if hb is not None else STATE_ENABLED
            hint = (f"; the drive takes writes only while disabled "
                    f"(state {proto.state_name(state)}): {way_out(state, node)}"
                    if hb is not None else
                    f"; the drive takes writes only while disabled ({PROG} disable "
                    f"--node {node})")
        why = ""
        if op:
            # the drive says why (ParamRefusal: the constraint and its bound)
            from .paramtree import POP_WRITE, refusal_text, wait_refusal
            ref = wait_refusal(link, node, POP_WRITE, mark, timeout)
            if ref is not None and ref.signals["Constraint"] != 0:
                why = ": " + refusal_text(
                    link, node, ref.signals["Status"], ref.signals["Constraint"],
                    ref.signals["ParamId"], ref.signals["Bound"], {label: value},
                    lambda n: read_param(link, node, n, timeout))
        raise ToolError(EXIT_PARAM, f"node {node} {name} {what}: "
                                    f"{proto.status_name(status)} (value in "
                                    f"force {_fmt32(resp.signals['Value'])}){why}{hint}")
    return resp


def _fmt32(x: float) -> str:
    """A float32 value with the digits it really has."""
    return f"{float(x):.7g}"


def format_param_response(proto: Protocol, resp: Decoded) -> str:
    s = resp.signals
    name = proto.param_label(s["ParamId"])
    unit = param_unit(name)
    op = "write" if s["Op"] else "read"
    mode = MODE_NAMES.get(int(s["Value"])) if name == "mode" and \
        float(s["Value"]).is_integer() else None
    return (f"node {resp.node} {op} {name} (id {s['ParamId']}): "
            f"{proto.status_name(s['Status'])}, value {_fmt32(s['Value'])}"
            + (f" {unit}" if unit else "") + (f" ({mode})" if mode else ""))


def param_value(name: str, value) -> float:
    """A parameter's value from the command line or a param file: a
    number, or for ``mode`` one of its names (adaptive, viscous, none,
    robust, pi). BadInput otherwise."""
    if isinstance(value, (int, float)):
        return float(value)
    text = str(value).strip()
    if text in MODE_CODES:
        if name != "mode":
            raise BadInput(f"{text!r} is a value of parameter mode, not of {name}")
        return float(MODE_CODES[text])
    try:
        out = float(text)
    except ValueError:
        out = math.nan
    if not math.isfinite(out):
        raise BadInput(f"not a finite number: {text!r}"
                       + (" (mode takes " + ", ".join(MODE_CODES) + " or 0..4)"
                          if name == "mode" else ""))
    return out


def parse_param_file(path: str, proto: Protocol) -> list[tuple[str, float,
                                                               int]]:
    """``param-write NAME VALUE`` lines (the format of model.master_lines,
    with any parameter of the DBC's table); blank lines and ``#`` comments
    are skipped. Returns (name, value, line) triples; BadInput names the
    file and line."""
    out = []
    for lineno, line in numbered_lines(path):
        text = line.split("#", 1)[0].strip()
        if not text:
            continue
        fields = text.split()
        if len(fields) != 3 or fields[0] != "param-write":
            raise BadInput(f"{path}:{lineno}: expected 'param-write NAME "
                           f"VALUE', got {text!r}")
        if fields[1] not in proto.param_ids:
            raise BadInput(f"{path}:{lineno}: unknown parameter "
                           f"{fields[1]!r}")
        try:
            value = param_value(fields[1], fields[2])
        except BadInput as exc:
            raise BadInput(f"{path}:{lineno}: {exc.message}") from None
        out.append((fields[1], value, lineno))
    return out

# ---------------------------------------------------------------------------
# run: the sender

@contextlib.contextmanager
def _sigterm_as_interrupt():
    """SIGTERM raises KeyboardInterrupt like Ctrl-C (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


class _Sender:
    """The SetVelocity frames of one run: each v_d of the scenario encoded and
    sent to the node, the wall time of the last one kept (the watchdog's
    silence counts from it)."""

    def __init__(self, link: Link, node: int, scenario_spec: str):
        self.link = link
        self.node = node
        self.scenario_spec = scenario_spec
        self.last_sent_s = time.time()

    def send(self, vd: float, vd_dot: float) -> None:
        """One SetVelocity (vd [m/s], vd_dot [m/s^2]); ToolError(EXIT_BAD_INPUT)
        when the values do not fit the frame."""
        try:
            msg = self.link.proto.encode("SetVelocity", self.node,
                                         {"Vd": vd, "VdDot": vd_dot})
        except ProtocolError as exc:
            raise ToolError(EXIT_BAD_INPUT, f"scenario {self.scenario_spec}: "
                                            f"{exc}") from None
        self.link.send_message(msg, "SetVelocity")
        self.last_sent_s = time.time()


def _run_scenario(spec: str):
    """--scenario parsed, or ToolError(EXIT_BAD_INPUT)."""
    try:
        return parse_scenario(spec)
    except ScenarioError as exc:
        raise ToolError(EXIT_BAD_INPUT, f"--scenario: {exc}") from None


def read_param(link: Link, node: int, name: str, timeout: float) -> float:
    """One parameter's value in force (ParamRead)."""
    resp = param_access(link, node, link.proto.param_ids[name], None, timeout)
    return float(resp.signals["Value"])


def scenario_peak(scenario, rate: float, duration: float) -> tuple[float, float]:
    """The largest |v_d| of the frames a run sends [m/s], and when [s]."""
    n = int(round(duration * rate))
    peak, at = 0.0, 0.0
    for k in range(n + 1):
        vd = abs(scenario(k / rate)[0])
        if vd > peak:
            peak, at = vd, k / rate
    return peak, at


def _check_scenario_speed(args: argparse.Namespace, link: Link, scenario) -> None:
    """Refuse (EXIT_BAD_INPUT) a scenario whose set-points the drive would
    refuse: |v_d| above its v_max (the refused frames do not feed the
    watchdog, and a loop pushed past 1.25 v_max faults on Overspeed)."""
    v_max = read_param(link, args.node, "v_max", args.timeout)
    peak, at = scenario_peak(scenario, args.rate, args.duration)
    if v_max > 0.0 and peak > v_max:
        raise ToolError(EXIT_BAD_INPUT,
                        f"--scenario {args.scenario} reaches |v_d| = {peak:.6g} m/s (at "
                        f"t = {at:.6g} s), above the drive's v_max = {v_max:.6g} m/s: the "
                        "drive refuses every such SetVelocity (its watchdog then trips, or "
                        "the axis faults on Overspeed); use a slower scenario (e.g. "
                        f"--scenario sine:{0.75 * v_max:.3g}:10), or raise the limit while "
                        f"disabled ({PROG} param write v_max {1.5 * peak:.3g} --node "
                        f"{args.node})")


def _run_start_state(args: argparse.Namespace, link: Link, scenario,
                     restore: dict) -> int:
    """The node's state before the run, after its first heartbeat (silent:
    EXIT_SILENT) and not in Fault/QuickStop (EXIT_DRIVE); the scenario
    within the drive's v_max; --telemetry-hz written first (its old value
    into ``restore``, which the end of the run writes back)."""
    proto, node = link.proto, args.node
    hb = wait_alive(link, node, args.timeout)
    state = hb.signals["State"]
    if state in (STATE_FAULT, STATE_QUICKSTOP):
        raise ToolError(EXIT_DRIVE, f"node {node} is in "
                                    f"{describe_state(proto, hb)}; clear it "
                                    f"first ({PROG} clear --node {node})")
    _check_scenario_speed(args, link, scenario)
    if args.telemetry_hz is not None:
        old = read_param(link, node, "telemetry_hz", args.timeout)
        resp = param_access(link, node, proto.param_ids["telemetry_hz"],
                            args.telemetry_hz, args.timeout)
        if old != float(resp.signals["Value"]):
            restore["telemetry_hz"] = old
        print(format_param_response(proto, resp))
    return state


def _restore_params(args: argparse.Namespace, link: Link, restore: dict) -> list[str]:
    """Write back what the run changed (after the drive stopped); lines for
    the summary. A write the drive refuses (in Fault it takes none) is said
    with the command that finishes the job."""
    out = []
    for name, value in restore.items():
        try:
            param_access(link, args.node, link.proto.param_ids[name], value, args.timeout)
            out.append(f"{name} restored to {format_value(value)} {param_unit(name)}".rstrip())
        except ToolError as exc:
            out.append(f"{name} NOT restored ({exc.message}); when the drive is "
                       f"disabled: {PROG} param write {name} {format_value(value)} "
                       f"--node {args.node}")
    return out


def _enable_refused(link: Link, node: int, timeout: float,
                    last: list[Decoded]) -> ToolError:
    """The error of an Enable that no heartbeat confirmed within timeout:
    EXIT_SILENT when none came at all, else EXIT_DRIVE with the last state."""
    if not last:
        return ToolError(EXIT_SILENT, f"node {node} is silent: no heartbeat "
                                      f"within {timeout:g} s after Enable on "
                                      f"{link.where}")
    return ToolError(EXIT_DRIVE, f"node {node} refused Enable: state still "
                                 f"{describe_state(link.proto, last[0])} "
                                 f"after {timeout:g} s; "
                                 f"{way_out(last[0].signals['State'], node)}")


def _enable_holding(args: argparse.Namespace, link: Link, scenario,
                    sender: _Sender, pacing: Pacing) -> float:
    """Send Enable and hold v_d(0) from just before it until a heartbeat
    shows OperationEnabled, so the watchdog never starves meanwhile.
    Returns the perf_counter time [s] the scenario starts at: one period
    after the last hold frame."""
    proto, node = link.proto, args.node
    period = 1.0 / args.rate
    vd0 = scenario(0.0)[0]
    sender.send(vd0, 0.0)
    pacing.hold_frames += 1
    mark = link.mark()
    link.send("Command", node, {"Command": proto.command_code("Enable")})
    give_up = time.perf_counter() + args.timeout
    next_t = time.perf_counter() + period
    last: list[Decoded] = []

    def seen(d: Decoded) -> bool:
        if d.name == "Heartbeat" and d.node == node:
            last[:] = [d]
            return d.signals["State"] != STATE_DISABLED
        return False

    while True:
        hb = link.wait_for(seen, max(0.0, next_t - time.perf_counter()),
                           after=mark)
        if hb is not None:
            if hb.signals["State"] == STATE_ENABLED:
                return next_t
            raise ToolError(EXIT_DRIVE, f"node {node} refused Enable: state "
                                        f"{describe_state(proto, hb)}; "
                                        f"{way_out(hb.signals['State'], node)}")
        now = time.perf_counter()
        if now >= give_up:
            raise _enable_refused(link, node, args.timeout, last)
        if now >= next_t:
            sender.send(vd0, 0.0)
            pacing.hold_frames += 1
            next_t += period
            if next_t < now:
                next_t = now + period


def _stream(args: argparse.Namespace, link: Link, scenario, sender: _Sender,
            stats: RunStats, pacing: Pacing,
            t_start: float) -> tuple[str, ToolError | None]:
    """The scenario's frames on absolute deadlines: frame k is due at
    t_start + k / rate [s, perf_counter] and carries the scenario at
    t = k / rate; a slot missed entirely is skipped, not sent late. Stops
    early when the drive goes to Fault/QuickStop. Returns (stop reason,
    error or None)."""
    period = 1.0 / args.rate
    n_frames = int(round(args.duration * args.rate))
    k = 0
    while k < n_frames:
        due = t_start + k * period
        now = time.perf_counter()
        if due > now:
            time.sleep(due - now)
            now = time.perf_counter()
        late = now - due
        if late > period:          # missed whole slots: skip them
            behind = min(int(late / period), n_frames - k)   # slots of the run only
            pacing.skipped_slots += behind
            k += behind
            if k >= n_frames:
                break
            due = t_start + k * period
            late = now - due
        pacing.late_max_s = max(pacing.late_max_s, late)
        sender.send(*scenario(k * period))
        pacing.frames += 1
        k += 1
        link.check_bus()
        lh = stats.last_hb
        if lh is not None and lh.signals["State"] in (STATE_FAULT, STATE_QUICKSTOP):
            stop_reason = "drive went to " + describe_state(link.proto, lh)
            return stop_reason, ToolError(EXIT_DRIVE, f"node {args.node} "
                                                      f"{stop_reason} during the run")
    return "duration reached", None


def _run_frames(args: argparse.Namespace, link: Link, scenario,
                sender: _Sender, stats: RunStats, pacing: Pacing,
                need_enable: bool) -> tuple[str, ToolError | None, int]:
    """Enable (when need_enable) and stream the scenario; Ctrl-C / SIGTERM
    and errors other than the bus's end it. Returns (stop reason, error or
    None, exit status)."""
    try:
        t_start = time.perf_counter()
        if need_enable:
            t_start = _enable_holding(args, link, scenario, sender, pacing)
        stats.window = not args.no_enable
        stop_reason, error = _stream(args, link, scenario, sender, stats,
                                     pacing, t_start)
        return stop_reason, error, EXIT_OK
    except KeyboardInterrupt:
        return "interrupted", None, EXIT_INTERRUPTED
    except ToolError as exc:
        if exc.code == EXIT_BUS:
            raise
        return f"error: {exc.message}", exc, EXIT_OK


def _await_watchdog(args: argparse.Namespace, link: Link,
                    sender: _Sender) -> dict:
    """--stop-mode silent: wait for the heartbeat that shows Fault with
    FaultCode Watchdog. Returns the summary's "watchdog" entry: tripped,
    and the time from the last SetVelocity to that heartbeat's arrival [s]
    (an upper bound of the trip time)."""
    proto, node = link.proto, args.node
    tripped = link.wait_for(
        lambda d: (d.name == "Heartbeat" and d.node == node
                   and d.signals["State"] == STATE_FAULT
                   and d.signals["FaultCode"] ==
                   proto.code_of("Heartbeat", "FaultCode", "Watchdog")),
        args.timeout, after=link.mark())
    return {"tripped": tripped is not None,
            "after_s": None if tripped is None else time.time() - sender.last_sent_s}


def _run_stop(args: argparse.Namespace, link: Link, sender: _Sender,
              info: dict, error: ToolError | None,
              code: int) -> tuple[ToolError | None, int]:
    """The end of a run: wait for the watchdog's trip (--stop-mode silent,
    into info["watchdog"]) or Disable and its confirmation (not after the
    drive's own Fault). Returns (error, exit status), updated."""
    node = args.node
    try:
        if args.stop_mode == "silent" and error is None:
            info["watchdog"] = _await_watchdog(args, link, sender)
            if not info["watchdog"]["tripped"] and code == EXIT_OK:
                error = ToolError(EXIT_CHECK_FAILED,
                                  f"node {node}: watchdog did not trip "
                                  f"within {args.timeout:g} s of silence")
        elif error is None or error.code != EXIT_DRIVE:
            try:
                command_and_confirm(link, node, "disable", args.timeout)
            except ToolError as exc:
                if error is None:
                    error = exc
    except KeyboardInterrupt:
        code = EXIT_INTERRUPTED
    return error, code


def _write_run_summary(args: argparse.Namespace, doc: dict) -> None:
    """The summary on stdout, and as JSON into --json."""
    sys.stdout.write(format_summary(doc))
    if args.json:
        try:
            with open(args.json, "w", encoding="utf-8") as fh:
                json.dump(doc, fh, indent=2)
                fh.write("\n")
        except OSError as exc:
            raise ToolError(EXIT_BAD_INPUT, f"cannot write {args.json}: "
                                            f"{exc.strerror}") from None


def cmd_run(args: argparse.Namespace, link: Link) -> int:
    """run: stream the scenario to the node and report how it went (master.py's
    RUN_HELP gives the steps)."""
    node = args.node
    scenario = _run_scenario(args.scenario)
    stats = RunStats(node, args.heartbeat_ms / 1e3)
    link.handlers.append(stats)
    link.count_node = node
    pacing = Pacing()
    info = {"node": node, "bus": link.where, "scenario": args.scenario,
            "scenario_text": scenario.text, "rate_hz": args.rate,
            "duration_s": args.duration, "stop_mode": args.stop_mode,
            "log": args.log}
    restore: dict[str, float] = {}
    state = _run_start_state(args, link, scenario, restore)
    rx_errors_start = link.last_heartbeat[node].signals["RxErrorCount"]
    sender = _Sender(link, node, args.scenario)
    if state == STATE_ENABLED:
        print(f"node {node} is already OperationEnabled; streaming at once")
    need_enable = not args.no_enable and state != STATE_ENABLED
    with _sigterm_as_interrupt():
        stop_reason, error, code = _run_frames(args, link, scenario, sender, stats,
                                               pacing, need_enable)
        stats.window = False
        error, code = _run_stop(args, link, sender, info, error, code)
    if restore:
        info["restored"] = _restore_params(args, link, restore)
    link.stop_reception()
    stats.finish()
    info["stop_reason"] = stop_reason
    _write_run_summary(args, run_summary(link, stats, pacing, info))
    for line in info.get("restored", []):
        print(line)
    if error is not None and error.code == EXIT_DRIVE:
        hb = link.last_heartbeat.get(node)
        rejected = max(0, hb.signals["RxErrorCount"] - rx_errors_start) if hb else 0
        more = (f"; the drive rejected {rejected} frame(s) during the run (heartbeat "
                "RxErrorCount)" if rejected else "")
        state = hb.signals["State"] if hb is not None else STATE_FAULT
        error = ToolError(error.code, f"{error.message}{more}; {way_out(state, node)}")
    if error is not None:
        raise error
    return code

# ---------------------------------------------------------------------------
# the other sub-commands

def cmd_state(args: argparse.Namespace, link: Link) -> int:
    """enable / disable / estop / clear."""
    proto = link.proto
    what = args.command
    node = args.node
    listen = 2.5 * args.heartbeat_ms / 1e3
    if node == BROADCAST_NODE:
        if what == "enable":
            raise ToolError(EXIT_BAD_INPUT, "enable cannot be broadcast (node "
                                            "63): enable one node at a time")
        nodes = sorted(discover_nodes(link, args.timeout, listen))
        cmd, accepted = COMMANDS[what]
        mark = link.mark()
        link.send("Command", BROADCAST_NODE,
                  {"Command": proto.command_code(cmd)})
        pending = set(nodes)
        deadline = time.monotonic() + args.timeout
        states: dict[int, Decoded] = {}

        def ok(d: Decoded) -> bool:
            if d.name == "Heartbeat" and d.node in pending:
                states[d.node] = d
                if d.signals["State"] in accepted:
                    pending.discard(d.node)
            return not pending

        link.wait_for(ok, max(0.0, deadline - time.monotonic()), after=mark)
        for n in nodes:
            if n in states:
                print(f"node {n}: {describe_state(proto, states[n])}")
        if pending:
            bad = ", ".join(
                f"node {n} " + (describe_state(proto, states[n])
                                if n in states else "silent")
                for n in sorted(pending))
            raise ToolError(EXIT_DRIVE, f"broadcast {cmd} not confirmed: {bad}")
        print(f"broadcast {cmd}: confirmed by {len(nodes)} node(s)")
        return EXIT_OK
    hb = wait_alive(link, node, args.timeout)
    st = hb.signals["State"]
    if what == "enable":
        if st in (STATE_FAULT, STATE_QUICKSTOP):
            raise ToolError(EXIT_DRIVE, f"node {node} cannot be enabled: state "
                                        f"{describe_state(proto, hb)}; clear "
                                        f"it first ({PROG} clear --node "
                                        f"{node})")
        if st == STATE_ENABLED:
            print(f"node {node}: already OperationEnabled")
            return EXIT_OK
        watchdog_ms = read_param(link, node, "watchdog_ms", args.timeout)
    hb = command_and_confirm(link, node, what, args.timeout)
    print(f"node {node}: {describe_state(proto, hb)}")
    if what == "enable":
        if watchdog_ms > 0:
            print(f"note: node {node}'s watchdog faults it (Watchdog) unless a "
                  f"SetVelocity frame comes at least every {watchdog_ms:g} ms (watchdog_ms): "
                  f"stream them now ({PROG} run --node {node} streams a scenario), or "
                  f"{PROG} disable --node {node}")
        else:
            print(f"note: node {node}'s watchdog is off (watchdog_ms 0): it holds the "
                  "last SetVelocity until told otherwise")
    return EXIT_OK


def ask(link: Link, node: int, query: str, answer: str, timeout: float,
        match: Callable[[Decoded], bool] = lambda d: True) -> Decoded:
    """Send the signal-less frame ``query`` to node and return its next
    ``answer`` frame that ``match`` accepts; ToolError(EXIT_SILENT) when
    none comes within timeout seconds."""
    mark = link.mark()
    link.send(query, node)
    resp = link.wait_for(lambda d: d.name == answer and d.node == node and match(d),
                         timeout, after=mark)
    if resp is None:
        raise ToolError(EXIT_SILENT, f"node {node} did not answer {query} within "
                                     f"{timeout:g} s on {link.where}")
    return resp


def _value_name(link: Link, message: str, signal: str, signals: dict) -> str:
    """signals[signal] by its name in the DBC's value table of message.signal,
    or its number when the table has none."""
    value = signals[signal]
    return link.proto.choices(message, signal).get(value, str(value))


def _ask_node(args: argparse.Namespace, link: Link, query: str, answer: str) -> dict:
    """The signals of --node's answer to the signal-less frame query, asked
    after a heartbeat of the node (ToolError(EXIT_SILENT) without one)."""
    wait_alive(link, args.node, args.timeout)
    return ask(link, args.node, query, answer, args.timeout).signals


def param_store(link: Link, node: int, save: bool, timeout: float) -> Decoded:
    """ParamSave or ParamLoad; the matching ParamStoreResponse.

    ToolError(EXIT_SILENT) without an answer, ToolError(EXIT_PARAM) with a
    status other than Ok (the message names it)."""
    name = "ParamSave" if save else "ParamLoad"
    op = 0 if save else 1
    resp = ask(link, node, name, "ParamStoreResponse", timeout,
               lambda d: d.signals["Op"] == op)
    s = resp.signals
    status = _value_name(link, "ParamStoreResponse", "Status", s)
    if s["Status"] != 0:
        bad = (f", parameter {link.proto.param_label(s['BadParamId'])}"
               if s["BadParamId"] else "")
        hint = ""
        if status == "RefusedInState":
            hb = link.last_heartbeat.get(node)
            if hb is not None and hb.signals["State"] == STATE_DISABLED:
                hint = (f"; an atomic set is open on the drive: let its master commit it, or "
                        f"{PROG} param abort --node {node}")
            else:
                hint = paramtree.state_hint(link, node)
        raise ToolError(EXIT_PARAM, f"node {node} {name}: {status}{bad}{hint}")
    return resp


def cmd_param(args: argparse.Namespace, link: Link) -> int:
    proto = link.proto
    node = args.node
    wait_alive(link, node, args.timeout)
    if args.param_command in ("save", "load"):
        resp = param_store(link, node, args.param_command == "save", args.timeout)
        s = resp.signals
        print(f"node {node} {args.param_command}: Ok, {s['Count']} parameter(s), "
              f"record {s['Seq']}")
        return EXIT_OK
    if args.param_command in ("apply", "restore"):
        items = parse_param_file(args.file, proto)
        paramtree.apply_atomic(link, node, [(n, v, f"{args.file}:{ln}") for n, v, ln in items],
                               args.timeout)
        if args.param_command == "restore":
            bad = paramtree.read_back(link, node, [(n, v, f"{args.file}:{ln}")
                                                   for n, v, ln in items], args.timeout)
            if bad:
                raise ToolError(EXIT_CHECK_FAILED, f"node {node}: restored, but "
                                + "; ".join(bad))
            print(f"{args.file}: {len(items)} parameter(s) restored, every one read back "
                  "bit exact")
        else:
            print(f"{args.file}: {len(items)} parameter(s) written")
        return EXIT_OK
    if args.param_command in ("list", "backup"):
        rows = paramtree.param_table(link, node, args.timeout)
        if args.param_command == "list":
            if getattr(args, "json", False):
                sys.stdout.write(json.dumps(rows, indent=2) + "\n")
            else:
                sys.stdout.write(paramtree.format_table(rows))
            return EXIT_OK
        text = paramtree.backup_text(rows, node, link.where)
        try:
            with open(args.file, "w", encoding="utf-8") as fh:
                fh.write(text)
        except OSError as exc:
            raise ToolError(EXIT_BAD_INPUT, f"cannot write {args.file}: "
                                            f"{exc.strerror}") from None
        writable = sum(1 for r in rows if not r["read_only"])
        print(f"{args.file}: {writable} parameter(s) of node {node} backed up "
              f"({len(rows) - writable} read-only as comments)")
        return EXIT_OK
    if args.param_command in ("defaults", "abort"):
        op = paramtree.OP_DEFAULTS if args.param_command == "defaults" else paramtree.OP_ABORT
        what = "ParamCommit " + ("Defaults" if op == paramtree.OP_DEFAULTS else "Abort")
        resp = paramtree.commit_op(link, node, op, 0, args.timeout)
        if resp.signals["Status"] != 0:
            raise paramtree.commit_refusal(link, node, resp, {}, None, what)
        if op == paramtree.OP_DEFAULTS:
            print(f"node {node}: factory defaults in force (the store is unchanged: "
                  f"{PROG} param save --node {node} keeps them over a restart)")
        else:
            print(f"node {node}: atomic set aborted, {resp.signals['Count']} staged "
                  "parameter(s) discarded")
        return EXIT_OK
    try:
        pid = proto.param_id(args.name)
    except ProtocolError as exc:
        raise ToolError(EXIT_BAD_INPUT, str(exc)) from None
    value = None if args.param_command == "read" else \
        param_value(proto.param_label(pid), args.value)
    resp = param_access(link, node, pid, value, args.timeout)
    print(format_param_response(proto, resp))
    return EXIT_OK


def cmd_version(args: argparse.Namespace, link: Link) -> int:
    s = _ask_node(args, link, "VersionQuery", "Version")
    numeric = _value_name(link, "Version", "Numeric", s)
    firmware = f"{s['FwMajor']}.{s['FwMinor']}.{s['FwPatch']}"
    foreign = "" if s["DeviceType"] == DEVICE_TYPE_EPAC else " (not an epac drive)"
    print(f"node {args.node}: firmware {firmware}, protocol {s['ProtocolVersion']}, "
          f"node id {s['NodeId']}, numeric {numeric}, device type "
          f"0x{s['DeviceType']:04X}{foreign}")
    return EXIT_OK


def cmd_port_status(args: argparse.Namespace, link: Link) -> int:
    s = _ask_node(args, link, "PortStatusQuery", "PortStatus")
    clock = _value_name(link, "PortStatus", "ClockSource", s)
    flags = ((" error-passive" if s["FlagErrorPassive"] else "")
             + (" bus-off" if s["FlagBusOff"] else ""))
    print(f"node {args.node}: CAN TEC {s['CanTec']} REC {s['CanRec']}{flags}, "
          f"bus-off entries {s['BusOffCount']}, received frames lost "
          f"{s['RxOverflowCount']}, tick overruns {s['TickOverrunCount']}, clock {clock}")
    return EXIT_OK


def format_frame(proto: Protocol, d: Decoded) -> str:
    s = d.signals
    head = f"{d.timestamp:.6f} node {d.node} {d.name}"
    if d.name == "Heartbeat":
        flags = [f[4:] for f in FLAG_SIGNALS if s.get(f)]
        return (f"{head} State={proto.state_name(s['State'])} "
                f"FaultCode={proto.fault_name(s['FaultCode'])} "
                f"flags={','.join(flags) or '-'} Counter={s['Counter']} "
                f"RxErrorCount={s['RxErrorCount']} "
                f"TxOverflowCount={s['TxOverflowCount']}")
    if d.name == TELEMETRY_D:
        flags = [f[4:] for f in ("FlagSaturated", "FlagModelBad", "FlagTravelBrake",
                                 "FlagSetpointLimited") if s.get(f)]
        pos = _fmt32(s["Position"]) + " m" if s["FlagPositionValid"] else "none"
        return (f"{head} Seq={s['Seq']} State={proto.state_name(s['State'])} "
                f"FaultCode={proto.fault_name(s['FaultCode'])} "
                f"flags={','.join(flags) or '-'} Position={pos}")
    body = " ".join(f"{k}={_fmt32(v) if isinstance(v, float) else v}"
                    for k, v in s.items())
    return f"{head} {body}"


def cmd_monitor(args: argparse.Namespace, link: Link) -> int:
    proto = link.proto
    node = args.node
    frames: queue.Queue = queue.Queue()
    link.handlers.append(lambda d: (node == BROADCAST_NODE or d.node == node)
                         and frames.put(d))
    link.start()
    trackers: dict[tuple[int, str], SeqTracker] = {}
    end = math.inf if args.duration <= 0 else time.monotonic() + args.duration
    first_deadline = time.monotonic() + args.timeout
    heard = False
    shown = collections.Counter()
    try:
        with _sigterm_as_interrupt():
            while time.monotonic() < end:
                link.check_bus()
                try:
                    d = frames.get(timeout=0.05)
                except queue.Empty:
                    if not heard and time.monotonic() > first_deadline:
                        raise ToolError(EXIT_SILENT, f"node {node} is silent: "
                                        f"no heartbeat within "
                                        f"{args.timeout:g} s on {link.where}")
                    continue
                if d.name == "Heartbeat":
                    heard = True
                if d.name in SAMPLE_NAMES:
                    t = trackers.setdefault((d.node, d.name), SeqTracker())
                    if t.update(d.signals["Seq"]):
                        g = t.gaps[-1] if t.gaps else None
                        if g is not None:
                            print(f"# node {d.node} {d.name}: Seq gap "
                                  f"{g.before}->{g.after} ({g.missing} "
                                  "missing)")
                    if args.no_telemetry:
                        continue
                shown[d.name] += 1
                print(format_frame(proto, d))
    except KeyboardInterrupt:
        pass
    print("# frames: " + _counts(dict(sorted(link.rx_counts.items()))))
    for (n, name), t in sorted(trackers.items()):
        print(f"# node {n} {name}: {t.count} frames, {t.gap_count} Seq gaps "
              f"({t.missing} missing)")
    if not heard:
        raise ToolError(EXIT_SILENT, f"node {node} is silent: no heartbeat "
                                     f"on {link.where}")
    return EXIT_OK


from .scope import cmd_scope  # noqa: E402 (the scope is a command like the others)

COMMAND_FUNCS = {"scope": cmd_scope, "run": cmd_run, "enable": cmd_state, "disable": cmd_state,
                 "estop": cmd_state, "clear": cmd_state, "param": cmd_param,
                 "version": cmd_version, "monitor": cmd_monitor,
                 "port-status": cmd_port_status}
