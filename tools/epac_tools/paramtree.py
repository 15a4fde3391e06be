"""The drive's parameter tree for epac-master: why a refusal happened, atomic
sets, list, backup, restore and the factory reset.

- ``refusal_text`` turns what the drive says about a refused value (the
  ParamRefusal frame after a refused ParamWrite or ParamStage, or a refused
  ParamCommitResponse: the parameter named, the constraint and the bound it
  sets on that parameter) into a sentence that names the bound, its
  equation, and the values it was checked with.
- ``apply_atomic`` writes a set of parameters as one atomic set: ParamCommit
  Begin, one ParamStage per parameter, ParamCommit Commit with their count.
  The drive validates the whole once and applies all or nothing, so the
  order of the set never matters and a refusal leaves the drive exactly as
  it was (docs/protocol.md "Atomic parameter sets").
- ``param_table`` reads every parameter of the DBC's ParamId table from the
  drive; the unit, range, meaning and flags come from the firmware's own
  table (firmware/src/epac_param_table.c through the SIL library,
  ``epac_tools.sil.param_info``) when the library is built, else only the
  unit is known (``commands.param_unit``).
- Backups are ``param-write NAME VALUE`` files (the format ``param apply``
  reads) whose values are the float32 values read, written with repr(): a
  restore writes the very bits read back.
"""

from __future__ import annotations

import datetime
import math
import struct
from typing import Callable, Iterable, Mapping

from .errors import EXIT_PARAM, EXIT_SILENT, ToolError
from .link import PROG, Link
from .protocol import STATE_ENABLED

#: ParamCommit / ParamCommitResponse Op codes (the DBC's value table).
OP_BEGIN, OP_COMMIT, OP_ABORT, OP_DEFAULTS = 0, 1, 2, 3
#: ParamResponse / ParamRefusal Op codes.
POP_READ, POP_WRITE, POP_STAGE = 0, 1, 2

#: epac_param_info_t.flags (firmware/include/epac/epac_params.h).
PF_INTEGER, PF_MIN_EXCL, PF_ZERO_OFF, PF_READ_ONLY = 0x01, 0x02, 0x04, 0x08
PF_DRIVE, PF_MAX_EXCL, PF_SIGN, PF_POSITIVE, PF_BOARD = 0x10, 0x20, 0x40, 0x80, 0x100

#: The parameters the drive names read-only (the port's); used when the
#: firmware's table cannot be read (no SIL library).
READ_ONLY_NAMES = ("dt", "node_id")


def float32(x: float) -> float:
    """x rounded to float32, as the frame carries it."""
    return struct.unpack("<f", struct.pack("<f", float(x)))[0]


def exact_text(x: float) -> str:
    """A float32 value as the shortest decimal that reads back to the same
    float32 (a backup's values: bit exact through a restore)."""
    x = float32(x)
    for digits in range(6, 18):
        text = f"{x:.{digits}g}"
        if float32(float(text)) == x or (math.isnan(x) and "nan" in text):
            return text
    return repr(x)


def table_info(name: str) -> dict | None:
    """The firmware's table entry of ``name`` (epac_tools.sil.param_info),
    or None when the SIL library is not there or has no such name."""
    try:
        from . import sil
        return sil.param_info(name)
    except Exception:  # no library built, an old one: the table is optional
        return None


def range_text(info: dict | None) -> str:
    """'[1e-3, 1e6]', '(0, 1)', '0 (off) or [1, 6e4]', '-1 or +1', with
    ', whole' for integers; '?' without the table."""
    if info is None:
        return "?"
    fl = info["flags"]
    if fl & PF_SIGN:
        return "-1 or +1"
    lo = "(" if fl & PF_MIN_EXCL else "["
    hi = ")" if fl & PF_MAX_EXCL else "]"
    text = f"{lo}{info['min']:.7g}, {info['max']:.7g}{hi}"
    if fl & PF_ZERO_OFF:
        text = "0 (off) or " + text
    if fl & PF_INTEGER:
        text += ", whole"
    return text


# ---------------------------------------------------------------------------
# refusals

#: What each constraint means: (text with {name}, {bound}, {unit}; the
#: equation or source it comes from).  The codes are the DBC's Constraint
#: table (epac_constraint_t in firmware/include/epac/epac_params.h).
CONSTRAINTS = {
    "Finite": ("{name} must be a finite number", ""),
    "Min": ("{name} must be {ge} {bound} {unit}", "its range in the firmware's table"),
    "Max": ("{name} must be {le} {bound} {unit}", "its range in the firmware's table"),
    "Integer": ("{name} must be a whole number", "its range in the firmware's table"),
    "Sign": ("{name} must be -1 or +1", "its range in the firmware's table"),
    "FsAtLeastFc": ("{name} must be >= fc = {bound} {unit}", "f_M >= f_m, Table 1"),
    "ObserverL1": ("{name} must be > {bound} {unit}",
                   "A - Lc Hurwitz: l1 > -(sigma1 + sigma2)/m, eqs. (9)-(14)"),
    "ObserverL2": ("{name} must be < {bound}", "A - Lc Hurwitz: l2 < 1, eqs. (9)-(14)"),
    "VelocityLoop": ("{name} must be <= {bound} {unit}",
                     "the sampled velocity loop k dt <= 1, eq. (16)"),
    "ObserverStep": ("{name} must be <= {bound} {unit}",
                     "the observer's accuracy dt |M(q)|_inf <= 2 at |v| = v_max, eq. (14), "
                     "epac_observer.h"),
    "AdaptLoop": ("{name} must be < {bound} {unit}",
                  "the sampled adaptation loop N_a = dt gamma (sigma1/m)^2 phi_max^2 / k "
                  "< 1, eq. (17), epac_adapt.h"),
    "RobustPredictor": ("{name} must be <= {bound} {unit}",
                        "the robust mode's velocity predictor rob_lo dt <= 1"),
    "PiLoop": ("{name} must be < {bound} {unit}", "the sampled PI loop ki dt^2 < 4 - 2 k dt"),
    "TelemetryRate": ("{name} must be <= {bound} {unit}",
                      "at most one telemetry sample per control period, 1/dt"),
    "Brake": ("{name}: stops of category 1 and travel limits need a deceleration to brake at: "
              "a_max > 0 or force_max > 0", "the drive's stops"),
    "Port": ("the port (board) refused {name}", "the port's own checks"),
    "StageNever": ("no atomic set is open: none was begun since the drive started (was it "
                   "reset?)", ""),
    "StageClosed": ("no atomic set is open: the last one was closed by a commit", ""),
    "StageAborted": ("no atomic set is open: the last one was aborted", ""),
    "StageExpired": ("no atomic set is open: the last one expired (5 s without a frame)", ""),
    "StageLeftState": ("no atomic set is open: the last one was discarded when the drive "
                       "left SwitchOnDisabled (an Enable or EmergencyStop)", ""),
    "StageCount": ("the drive staged {bound} parameter(s), not the number sent (a frame was "
                   "lost or refused)", ""),
    "StageOpen": ("an atomic set is open on the drive ({bound} parameter(s) staged): let its "
                  "master commit it, or {prog} param abort --node {node} (it also expires "
                  "after 5 s without a frame)", ""),
}


def _value(v: float) -> str:
    return f"{float(v):.7g}"


def refusal_text(link: Link, node: int, status: int, constraint: int, pid: int,
                 bound: float, values: Mapping[str, float] | None = None,
                 read: Callable[[str], float] | None = None) -> str:
    """One sentence of why the drive refused: the named parameter's value,
    the others it was checked with (``values``: what was written or staged),
    the bound and where it comes from.  ``read(name)`` gives a value in
    force for the named parameter when ``values`` lacks it (None: not read).
    """
    proto = link.proto
    cname = proto.choices("ParamRefusal", "Constraint").get(int(constraint), "")
    name = proto.param_label(pid) if pid else ""
    info = table_info(name) if name else None
    from .commands import param_unit   # the units epac-master prints
    unit = param_unit(name) if name else ""
    values = dict(values or {})
    if cname in ("", "None"):
        return ""   # a refusal of the id or in this state: the status says it
    text, source = CONSTRAINTS.get(cname, (cname, ""))
    fl = info["flags"] if info else 0
    ge = ">" if fl & PF_MIN_EXCL else ">="
    le = "<" if fl & PF_MAX_EXCL else "<="
    if cname == "Min" and fl & PF_ZERO_OFF:
        ge = "0 (off) or " + ge
    body = text.format(name=name, bound=_value(bound) if cname not in (
        "StageCount", "StageOpen") else f"{bound:g}", unit=unit, ge=ge, le=le,
        prog=PROG, node=node).replace("  ", " ").rstrip()
    if cname == "VelocityLoop" and name == "dt" and read is not None:
        # dt is the port's (read-only): the bound that matters is k's, 1/dt
        try:
            dt = values.get("dt", read("dt"))
            drive_bound = f"dt <= 1/k = {_value(bound)} s"
            name, unit, bound = "k", param_unit("k"), 1.0 / dt
            values.setdefault("dt", dt)
            body = f"k must be <= 1/dt = {_value(bound)} {unit} ({drive_bound})"
        except (ToolError, ZeroDivisionError):
            pass
    # the value of the parameter named, and what it was checked with
    head = ""
    if name:
        value = values.get(name)
        if value is None and read is not None:
            try:
                value = read(name)
            except ToolError:
                value = None
        others = [f"{n} {_value(v)}" for n, v in values.items() if n != name]
        if value is not None:
            head = f"{name} {_value(value)}"
            if others:
                head += " with " + ", ".join(others)
            head += ": "
        elif others:
            head = "with " + ", ".join(others) + ": "
    if cname in ("Min", "Max") and info is not None:
        body += f" (range {range_text(info)})"
    return head + body + (f" ({source})" if source else "")


def wait_refusal(link: Link, node: int, op: int, mark: int, timeout: float):
    """The ParamRefusal of op (POP_WRITE, POP_STAGE) that follows a refused
    ParamResponse (sent after ``mark``), or None (a drive of protocol 5 or
    older sends none)."""
    if "ParamRefusal" not in link.proto._by_name:
        return None
    return link.wait_for(lambda d: d.name == "ParamRefusal" and d.node == node
                         and d.signals["Op"] == op, timeout, after=mark)


# ---------------------------------------------------------------------------
# atomic sets

def commit_op(link: Link, node: int, op: int, count: int, timeout: float):
    """One ParamCommit (op, count) and its ParamCommitResponse, decoded;
    ToolError(EXIT_SILENT) without an answer."""
    mark = link.mark()
    link.send("ParamCommit", node, {"Op": op, "Count": count})
    resp = link.wait_for(lambda d: d.name == "ParamCommitResponse" and d.node == node
                         and d.signals["Op"] == op, timeout, after=mark)
    if resp is None:
        opname = link.proto.choices("ParamCommit", "Op").get(op, str(op))
        raise ToolError(EXIT_SILENT, f"node {node} did not answer ParamCommit {opname} within "
                                     f"{timeout:g} s on {link.where}")
    return resp


def state_hint(link: Link, node: int) -> str:
    """'; the drive takes ... : <the command that gets out of its state>'."""
    from .commands import way_out
    hb = link.last_heartbeat.get(node)
    state = hb.signals["State"] if hb is not None else STATE_ENABLED
    return (f"; the drive takes parameters only while disabled (state "
            f"{link.proto.state_name(state)}): {way_out(state, node)}")


def commit_refusal(link: Link, node: int, resp, values: Mapping[str, float],
                   read: Callable[[str], float] | None, what: str) -> ToolError:
    """The ToolError of a refused ParamCommitResponse ``resp``."""
    s = resp.signals
    status = link.proto.status_name(s["Status"])
    why = refusal_text(link, node, s["Status"], s["Constraint"], s["BadParamId"], s["Bound"],
                       values, read)
    hint = state_hint(link, node) if status == "RefusedInState" else ""
    return ToolError(EXIT_PARAM, f"node {node} {what}: {status}" + (f": {why}" if why else "")
                     + hint)


def apply_atomic(link: Link, node: int, items: Iterable[tuple[str, float, str]],
                 timeout: float, say: Callable[[str], None] = print) -> int:
    """Write every (name, value, where) of items as one atomic set (the last
    value of a name repeated wins); ``where`` names the item in a refusal
    (e.g. 'gains.txt:3').  Returns the number of parameters applied.
    ToolError(EXIT_PARAM) on any refusal: a refused ParamStage aborts the
    set, a refused Commit applies nothing; either way the drive is as it
    was.  ToolError(EXIT_SILENT) when the drive does not answer (a stage
    left open expires on the drive after 5 s)."""
    proto = link.proto
    staged: dict[str, tuple[float, str]] = {}
    for name, value, where in items:
        staged.pop(name, None)
        staged[name] = (float(value), where)
    resp = commit_op(link, node, OP_BEGIN, 0, timeout)
    if resp.signals["Status"] != 0:
        raise commit_refusal(link, node, resp, {}, None, "ParamCommit Begin")
    values = {n: v for n, (v, _) in staged.items()}

    def read(name: str) -> float:
        from .commands import read_param
        return read_param(link, node, name, timeout)

    for name, (value, where) in staged.items():
        pid = proto.param_ids[name]
        mark = link.mark()
        link.send("ParamStage", node, {"ParamId": pid, "Value": value})
        r = link.wait_for(lambda d: (d.name == "ParamResponse" and d.node == node
                                     and d.signals["ParamId"] == pid
                                     and d.signals["Op"] == POP_STAGE), timeout, after=mark)
        if r is None:
            _abort_quietly(link, node, timeout)
            raise ToolError(EXIT_SILENT, f"{where}: node {node} did not answer ParamStage "
                                         f"{name} within {timeout:g} s on {link.where}")
        if r.signals["Status"] != 0:
            status = proto.status_name(r.signals["Status"])
            ref = wait_refusal(link, node, POP_STAGE, mark, timeout)
            why = (refusal_text(link, node, ref.signals["Status"], ref.signals["Constraint"],
                                ref.signals["ParamId"], ref.signals["Bound"], {name: value})
                   if ref is not None else "")
            _abort_quietly(link, node, timeout)
            hint = state_hint(link, node) if status == "RefusedInState" else ""
            raise ToolError(EXIT_PARAM, f"{where}: node {node} ParamStage {name} = "
                                        f"{_value(value)}: {status}"
                                        + (f": {why}" if why else "") + f"{hint}; nothing "
                                        "was applied (the set was aborted)")
    resp = commit_op(link, node, OP_COMMIT, len(staged), timeout)
    if resp.signals["Status"] != 0:
        err = commit_refusal(link, node, resp, values, read, "ParamCommit Commit")
        bad = proto.param_label(resp.signals["BadParamId"]) if resp.signals["BadParamId"] \
            else ""
        if bad not in staged and bad == "dt" and "k" in staged and \
                proto.choices("ParamRefusal", "Constraint").get(
                    resp.signals["Constraint"]) == "VelocityLoop":
            bad = "k"   # dt is the port's: the line to change is k's
        where = staged[bad][1] + ": " if bad in staged else ""
        raise ToolError(EXIT_PARAM, f"{where}{err.message}; nothing was applied, the drive "
                                    "is as it was")
    say(f"node {node}: {len(staged)} parameter(s) applied as one atomic set")
    return len(staged)


def _abort_quietly(link: Link, node: int, timeout: float) -> None:
    """Abort the set after a refusal (a drive that does not answer lets it
    expire)."""
    try:
        commit_op(link, node, OP_ABORT, 0, timeout)
    except ToolError:
        pass


# ---------------------------------------------------------------------------
# the tree: list, backup, restore

def param_table(link: Link, node: int, timeout: float) -> list[dict]:
    """Every parameter of the DBC's table, read from the drive: id, name,
    value (float32 as read), unit, range, meaning, read_only."""
    from .commands import param_access, param_unit
    rows = []
    for name, pid in sorted(link.proto.param_ids.items(), key=lambda kv: kv[1]):
        resp = param_access(link, node, pid, None, timeout)
        info = table_info(name)
        ro = bool(info["flags"] & PF_READ_ONLY) if info else name in READ_ONLY_NAMES
        rows.append({"id": pid, "name": name, "value": float(resp.signals["Value"]),
                     "unit": param_unit(name), "range": range_text(info),
                     "meaning": info["doc"] if info else "", "read_only": ro})
    return rows


def format_table(rows: list[dict]) -> str:
    """The rows of ``param_table`` as an aligned text table."""
    head = ("id", "name", "value", "unit", "range", "ro", "meaning")
    lines = [[str(r["id"]), r["name"], exact_text(r["value"]), r["unit"] or "-",
              r["range"], "ro" if r["read_only"] else "", r["meaning"]] for r in rows]
    widths = [max(len(h), *(len(line[i]) for line in lines)) for i, h in enumerate(head[:-1])]
    out = ["  ".join(h.ljust(w) for h, w in zip(head[:-1], widths)) + "  " + head[-1]]
    for line in lines:
        out.append("  ".join(c.ljust(w) for c, w in zip(line[:-1], widths)) + "  " + line[-1])
    return "\n".join(out) + "\n"


def backup_text(rows: list[dict], node: int, where: str) -> str:
    """A backup file: a header, one 'param-write NAME VALUE' line per
    writable parameter (the value read, bit exact), the read-only ones as
    comments."""
    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M:%S UTC")
    out = [f"# epac parameter backup of node {node} on {where}, {now}",
           f"# {PROG} param restore FILE writes it back as one atomic set (bit exact)"]
    for r in rows:
        line = f"param-write {r['name']} {exact_text(r['value'])}"
        out.append(f"# read-only: {line}" if r["read_only"] else line)
    return "\n".join(out) + "\n"


def read_back(link: Link, node: int, items: Iterable[tuple[str, float, str]],
              timeout: float) -> list[str]:
    """Read every parameter of items back; the differences (float32 bits),
    as text lines, [] when every one is exact."""
    from .commands import read_param
    bad = []
    for name, value, where in items:
        got = read_param(link, node, name, timeout)
        if struct.pack("<f", got) != struct.pack("<f", float32(value)):
            bad.append(f"{where}: {name} reads {exact_text(got)}, not {exact_text(value)}")
    return bad
