"""The SIL in-process: epac-sil's batch run from Python, through ctypes.

``run()`` is ``epac-sil`` without the process and without the files: the
shared library build/host/libepacsil.so (``make``; the same objects as
epac-sil) parses the arguments with epac-sil's own parser, runs the same
batch run and hands back the trace rows and summary.json's text::

    from epac_tools import sil
    r = sil.run(scenario="sine", duration=10, rate=1000, mode="adaptive",
                params={"plant.sigma0": 120}, seed=1, paper=True)
    r["trace"]["v"]                     # numpy array, m/s, one value per trace row
    r["metrics"]["rms_err_m_per_s"]     # summary.json's "metrics"
    r["counters"]["saturations"]        # summary.json's "counters"
    r["status"]                         # "ok" or "fault" (summary.json's outcome.status)

Names and units are trace.csv's and summary.json's (docs/sil.md "Outputs"):
trace columns t [s], vd [m/s], vd_dot [m/s^2], v [m/s], u [N], z [m],
zhat [m], vhat [m/s], alpha [-], ahat [-], x_m [m] (the plant's position;
the columns and their order are the library's, ``trace_columns()``);
``params`` takes every ``--set NAME=VALUE`` name (``epac-sil --help``), SI
units.

What "bit-identical to epac-sil with the same arguments" means here, and what
tests/python/test_campaign_sil.py checks: ``r["argv"]`` is the epac-sil
command line of the same run; for it,

* every trace value, printed as trace.csv prints it (``t`` with ``%.6f``, the
  others with ``%.9g``, see ``trace_csv_lines``), is the text of the same
  field of epac-sil's trace.csv: the arrays hold the very doubles the C side
  printed, before rounding;
* ``r["summary"]`` is summary.json parsed (the library writes it with the
  same writer), so ``metrics`` and ``counters`` equal summary.json's exactly.

Outcomes follow epac-sil's exit status (docs/sil.md "Exit status"): a run that
ran returns, with ``r["exit_status"]`` 0 (ok) or 3 (the drive faulted or the
state went non-finite: ``r["status"] == "fault"``, ``r["reason"]`` says why).
A bad option, parameter or scenario (exit status 2) raises
``SilConfigError`` with epac-sil's message, which names the parameter;
exit status 1 raises ``SilIOError``. Nothing a caller passes can crash the
process: every value goes through epac-sil's parser and checks.

One simulation at a time per process: the firmware reaches its world
through the HAL, whose SIL port is a process-global binding
(``sil_port_bind``), so a process runs one simulation at a time. A second
thread calling ``run()`` while one runs gets ``SilBusyError`` (or waits,
with ``wait=True``). Parallel runs need processes (Dask workers with
``processes=True``, one thread each: ``epac-campaign`` does that).

The library is found like the DBC (``protocol.find_dbc``): ``lib=`` /
``$EPAC_SIL_LIB``, then build/host/libepacsil.so in the repository holding
this package, then upwards from the current directory.
"""

from __future__ import annotations

import ctypes
import json
import math
import numbers
import os
import pathlib
import threading
from typing import Any, Iterator, Mapping

import numpy as np

#: Where the library lives inside the repository (make builds it).
LIB_RELATIVE = pathlib.Path("build") / "host" / "libepacsil.so"
#: Environment variable that overrides the library's location.
LIB_ENV = "EPAC_SIL_LIB"
#: The sil_lib.h interface this module is written for (SIL_LIB_ABI_VERSION).
ABI_VERSION = 2

#: epac-sil's exit status / sil_status_t.
EXIT_OK, EXIT_IO, EXIT_CONFIG, EXIT_FAULT = 0, 1, 2, 3
#: The buses run() offers: none (the drive's API called directly) and the
#: in-process protocol (the in-process master over the inproc bus).
BUSES = ("none", "inproc")

_ERR_LEN = 8192


class SilError(Exception):
    """A run that could not run; ``status`` is epac-sil's exit status."""

    status = EXIT_IO


class SilConfigError(SilError, ValueError):
    """A bad option, parameter or scenario (epac-sil's exit status 2); the
    message is epac-sil's and names it."""

    status = EXIT_CONFIG


class SilIOError(SilError):
    """The run could not open or write what it needed (exit status 1)."""

    status = EXIT_IO


class SilBusyError(SilError, RuntimeError):
    """Another thread of this process is running a simulation."""

    status = EXIT_IO


# --------------------------------------------------------------------------
# the library

def find_library(path: str | os.PathLike | None = None) -> pathlib.Path:
    """The libepacsil.so to load.

    Order: ``path`` if given, then $EPAC_SIL_LIB, then build/host/libepacsil.so
    in the repository that holds this package (tools/epac_tools/ -> ../../),
    then the same relative path searched upwards from the current directory.
    Raises FileNotFoundError naming every place tried.
    """
    if path is not None:
        p = pathlib.Path(path)
        if not p.is_file():
            raise FileNotFoundError(f"{p}: SIL library not found")
        return p
    tried = []
    env = os.environ.get(LIB_ENV)
    if env:
        p = pathlib.Path(env)
        if p.is_file():
            return p
        tried.append(f"{p} (${LIB_ENV})")
    here = pathlib.Path(__file__).resolve().parent
    candidates = [parent / LIB_RELATIVE for parent in here.parents]
    candidates += [parent / LIB_RELATIVE
                   for parent in [pathlib.Path.cwd(), *pathlib.Path.cwd().parents]]
    for p in candidates:
        if p.is_file():
            return p
        tried.append(str(p))
    raise FileNotFoundError("libepacsil.so not found (run `make`, or set $EPAC_SIL_LIB); "
                            "tried: " + ", ".join(dict.fromkeys(tried)))


_lib = None
_lib_lock = threading.Lock()
_run_lock = threading.Lock()   # one simulation at a time per process


def _load(path: str | os.PathLike | None = None):
    global _lib
    with _lib_lock:
        if _lib is not None:
            return _lib
        where = find_library(path)
        lib = ctypes.CDLL(str(where))
        lib.sil_lib_abi_version.restype = ctypes.c_int
        lib.sil_lib_abi_version.argtypes = []
        version = lib.sil_lib_abi_version()
        if version != ABI_VERSION:
            raise SilIOError(f"{where}: interface version {version}, this binding needs "
                             f"{ABI_VERSION} (rebuild with make)")
        argv_t = ctypes.POINTER(ctypes.c_char_p)
        lib.sil_lib_trace_header.restype = ctypes.c_char_p
        lib.sil_lib_trace_header.argtypes = []
        lib.sil_lib_check.restype = ctypes.c_int
        lib.sil_lib_check.argtypes = [ctypes.c_int, argv_t, ctypes.c_char_p, ctypes.c_size_t]
        lib.sil_lib_run.restype = ctypes.c_int
        lib.sil_lib_run.argtypes = [ctypes.c_int, argv_t, ctypes.c_int, ctypes.c_char_p,
                                    ctypes.c_size_t]
        lib.sil_lib_summary.restype = ctypes.c_char_p
        lib.sil_lib_summary.argtypes = []
        lib.sil_lib_trace.restype = ctypes.POINTER(ctypes.c_double)
        lib.sil_lib_trace.argtypes = [ctypes.POINTER(ctypes.c_uint64)]
        lib.sil_lib_release.restype = None
        lib.sil_lib_release.argtypes = []
        c_str_p = ctypes.POINTER(ctypes.c_char_p)
        c_dbl_p = ctypes.POINTER(ctypes.c_double)
        lib.sil_lib_param_info.restype = ctypes.c_int
        lib.sil_lib_param_info.argtypes = [ctypes.c_char_p, c_str_p, c_str_p, c_dbl_p, c_dbl_p,
                                           ctypes.POINTER(ctypes.c_uint), c_dbl_p]
        lib.sil_lib_validate.restype = ctypes.c_int
        lib.sil_lib_validate.argtypes = [ctypes.c_int, argv_t, c_dbl_p, ctypes.c_char_p,
                                         ctypes.c_size_t, c_dbl_p, ctypes.c_char_p,
                                         ctypes.c_size_t]
        lib.path = where
        _lib = lib
        return lib


def library_path() -> pathlib.Path:
    """The library this process uses (loading it if needed)."""
    return _load().path


def trace_columns() -> tuple[str, ...]:
    """trace.csv's columns, from the library (sil_trace_header)."""
    return tuple(_load().sil_lib_trace_header().decode().split(","))


# --------------------------------------------------------------------------
# arguments

def _text(name: str, value: Any) -> str:
    """One value as epac-sil's command line takes it: integers as digits,
    floats as the shortest text that reads back as the same double."""
    if isinstance(value, (bool, np.bool_)):
        raise SilConfigError(f"{name}: expected a number, got {value!r}")
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        return repr(float(value))
    if isinstance(value, str):
        if "\0" in value:
            raise SilConfigError(f"{name}: text with a NUL character")
        return value
    raise SilConfigError(f"{name}: expected a number, got {type(value).__name__} {value!r}")


def argv(scenario: str = "sine", duration: float = 10.0, rate: float = 1000.0,
         mode: str | None = "adaptive", params: Mapping[str, Any] | None = None,
         seed: int = 1, *, paper: bool = False, bus: str = "inproc",
         substeps: int | None = None, decimate: int | None = None,
         master_rate: float | None = None) -> list[str]:
    """The epac-sil arguments (after the program name) of a run; run() takes
    the same keywords. --paper comes first (later options override it),
    then the run's options, then every ``--set NAME=VALUE`` in the order
    of ``params``."""
    if bus not in BUSES:
        raise SilConfigError(f"bus: {bus!r} is not one of {', '.join(BUSES)} "
                             "(the binding runs without a bus or on the in-process bus)")
    out = ["--paper"] if paper else []
    out += ["--scenario", _text("scenario", scenario),
            "--duration", _text("duration", duration),
            "--rate", _text("rate", rate)]
    if substeps is not None:
        out += ["--substeps", _text("substeps", substeps)]
    if mode is not None:
        out += ["--mode", _text("mode", mode)]
    out += ["--seed", _text("seed", seed), "--bus", bus]
    if decimate is not None:
        out += ["--decimate", _text("decimate", decimate)]
    if master_rate is not None:
        out += ["--master-rate", _text("master_rate", master_rate)]
    for name, value in (params or {}).items():
        if not isinstance(name, str) or not name or "=" in name or "\0" in name:
            raise SilConfigError(f"params: {name!r} is not a parameter name "
                                 "(epac-sil --help lists them)")
        out += ["--set", f"{name}={_text(name, value)}"]
    return out


def _c_argv(args: list[str]):
    items = [b"epac-sil"] + [a.encode() for a in args]
    arr = (ctypes.c_char_p * (len(items) + 1))(*items, None)
    return len(items), arr


def check(**kwargs) -> list[str]:
    """Parse and check a run as epac-sil would, without running it; raises
    SilConfigError naming the bad option or parameter. Returns argv()."""
    args = argv(**kwargs)
    lib = _load()
    err = ctypes.create_string_buffer(_ERR_LEN)
    with _acquire(False):
        n, arr = _c_argv(args)
        st = lib.sil_lib_check(n, arr, err, _ERR_LEN)
    if st != EXIT_OK:
        raise _error(st, err.value.decode(errors="replace"))
    return args


class _acquire:
    """The process's one simulation slot."""

    def __init__(self, wait: bool):
        self.wait = wait

    def __enter__(self):
        if not _run_lock.acquire(blocking=self.wait):
            raise SilBusyError("another thread of this process is running a simulation; the "
                               "SIL's HAL port is process-global (sil_port_bind), so a process "
                               "runs one at a time: use processes (Dask workers with "
                               "processes=True, one thread each), or run(..., wait=True)")
        return self

    def __exit__(self, *exc):
        _run_lock.release()
        return False


def _error(status: int, message: str) -> SilError:
    if status == EXIT_CONFIG:
        return SilConfigError(message)
    if status == EXIT_IO and "another simulation" in message:
        return SilBusyError(message)
    return SilIOError(message)


# --------------------------------------------------------------------------
# the run

def run(scenario: str = "sine", duration: float = 10.0, rate: float = 1000.0,
        mode: str | None = "adaptive", params: Mapping[str, Any] | None = None,
        seed: int = 1, *, paper: bool = False, bus: str = "inproc",
        substeps: int | None = None, decimate: int | None = None,
        master_rate: float | None = None, trace: bool = True,
        wait: bool = False) -> dict:
    """Run epac-sil's batch run in this process and return its results.

    scenario, duration [s], rate [Hz], mode, seed, substeps, decimate,
    master_rate [Hz] are epac-sil's --scenario, --duration, --rate, --mode,
    --seed, --substeps, --decimate, --master-rate; params maps --set names
    to values (SI units); paper=True is --paper (the paper's idealised
    drive: no force or velocity limit); bus is "inproc" (epac-sil's default:
    the in-process master over the protocol) or "none" (the drive's API
    called directly; the same trace). trace=False skips the trace (faster;
    "trace" is None). wait=True waits for another thread's run instead of
    raising SilBusyError.

    Returns a dict: status ("ok" | "fault"), exit_status (0 | 3), reason,
    trace (column name -> numpy float64 array, or None), metrics and
    counters (summary.json's), summary (all of summary.json), summary_text
    (its text, byte for byte), argv (the epac-sil arguments of this run).
    Raises SilConfigError (naming the bad option or parameter), SilIOError,
    SilBusyError.
    """
    args = argv(scenario, duration, rate, mode, params, seed, paper=paper, bus=bus,
                substeps=substeps, decimate=decimate, master_rate=master_rate)
    return run_argv(args, trace=trace, wait=wait)


def run_argv(args: list[str], *, trace: bool = True, wait: bool = False) -> dict:
    """Run an epac-sil argument list (without the program name, as argv()
    makes it, or a campaign row's argv) in this process; returns as run().
    --out, --live and --help are epac-sil's only."""
    args = [str(a) for a in args]
    if any("\0" in a for a in args):
        raise SilConfigError("an argument with a NUL character")
    lib = _load()
    err = ctypes.create_string_buffer(_ERR_LEN)
    with _acquire(wait):
        n, arr = _c_argv(args)
        try:
            st = lib.sil_lib_run(n, arr, 1 if trace else 0, err, _ERR_LEN)
            if st not in (EXIT_OK, EXIT_FAULT):
                raise _error(st, err.value.decode(errors="replace"))
            text = lib.sil_lib_summary().decode()
            cols = None
            if trace:
                rows = ctypes.c_uint64(0)
                ptr = lib.sil_lib_trace(ctypes.byref(rows))
                names = trace_columns()
                if rows.value > 0:
                    view = np.ctypeslib.as_array(ptr, shape=(rows.value, len(names)))
                    data = np.array(view.T, dtype=np.float64, order="C")   # a copy
                else:
                    data = np.empty((len(names), 0), dtype=np.float64)
                cols = {name: data[i] for i, name in enumerate(names)}
        finally:
            lib.sil_lib_release()
    summary = json.loads(text)
    return {
        "status": summary["outcome"]["status"],
        "exit_status": st,
        "reason": summary["outcome"]["reason"],
        "trace": cols,
        "metrics": summary["metrics"],
        "counters": summary["counters"],
        "summary": summary,
        "summary_text": text,
        "argv": args,
    }


# --------------------------------------------------------------------------
# the firmware's parameter table and validation, without a run

#: The figures sil_lib_validate fills, in the order of sil_lib.h's
#: SIL_LIB_FIG_* (each beside the bound the firmware holds it to).
FIGURES = ("k_dt", "observer_step", "adapt_loop", "rob_lo_dt", "ki_dt2", "ki_bound",
           "speed_bound_m_per_s", "dt_s")


def param_info(name: str) -> dict | None:
    """The firmware's parameter table entry of ``name`` (the table of
    firmware/src/epac_param_table.c, read through the library): id, unit,
    doc, min, max, flags and the firmware's default; None when no parameter
    has that name."""
    lib = _load()
    unit, doc = ctypes.c_char_p(), ctypes.c_char_p()
    lo, hi, dflt = ctypes.c_double(), ctypes.c_double(), ctypes.c_double()
    flags = ctypes.c_uint()
    pid = lib.sil_lib_param_info(name.encode(), ctypes.byref(unit), ctypes.byref(doc),
                                 ctypes.byref(lo), ctypes.byref(hi), ctypes.byref(flags),
                                 ctypes.byref(dflt))
    if pid < 0:
        return None
    return {"id": pid, "name": name, "unit": unit.value.decode(), "doc": doc.value.decode(),
            "min": lo.value, "max": hi.value, "flags": flags.value, "default": dflt.value}


def validate(values: Mapping[str, float]) -> dict:
    """The drive's own validation (epac_settings_validate) of its defaults
    with ``values`` (parameter table names, SI units) written over them in
    order, as the drive does for ParamWrite. Returns {"ok", "status" (the
    firmware's status code, 0 = ok), "bad" (the refused parameter's name or
    None), "message", "figures" (FIGURES -> value)}. No simulation runs."""
    lib = _load()
    items = [(str(k), float(v)) for k, v in values.items()]
    names = (ctypes.c_char_p * (len(items) + 1))(*[k.encode() for k, _ in items], None)
    vals = (ctypes.c_double * max(1, len(items)))(*[v for _, v in items])
    bad = ctypes.create_string_buffer(64)
    err = ctypes.create_string_buffer(_ERR_LEN)
    fig = (ctypes.c_double * len(FIGURES))()
    st = lib.sil_lib_validate(len(items), names, vals, bad, len(bad), fig, err, _ERR_LEN)
    return {"ok": st == 0, "status": st, "bad": bad.value.decode() or None,
            "message": err.value.decode(errors="replace"),
            "figures": dict(zip(FIGURES, list(fig)))}


# --------------------------------------------------------------------------
# trace.csv from the arrays

def _g(x: float) -> str:
    """%.9g as glibc's printf writes it (a NaN with its sign bit is -nan)."""
    if math.isnan(x):
        return "-nan" if math.copysign(1.0, x) < 0 else "nan"
    return "%.9g" % x


def _f6(x: float) -> str:
    if math.isnan(x):
        return "-nan" if math.copysign(1.0, x) < 0 else "nan"
    return "%.6f" % x


def trace_csv_lines(trace: Mapping[str, np.ndarray]) -> Iterator[str]:
    """trace.csv's lines (without newlines), header first, from run()'s
    trace, formatted as epac-sil formats them: t with %.6f, the rest %.9g."""
    names = trace_columns()
    yield ",".join(names)
    cols = [np.asarray(trace[n], dtype=np.float64).tolist() for n in names]
    fmts = [_f6] + [_g] * (len(names) - 1)
    for row in zip(*cols):
        yield ",".join(f(x) for f, x in zip(fmts, row))


def write_run_dir(result: dict, out_dir: str | os.PathLike) -> pathlib.Path:
    """Write a run's trace.csv and summary.json into out_dir as epac-sil
    does (no bus.log), for ``epac-log plot`` and ``compare``."""
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if result.get("trace") is None:
        raise ValueError("the run was made with trace=False: no trace to write")
    tmp = out / "trace.csv.partial"
    with open(tmp, "w", newline="") as f:
        for line in trace_csv_lines(result["trace"]):
            f.write(line + "\n")
    tmp.replace(out / "trace.csv")
    tmp = out / "summary.json.partial"
    tmp.write_text(result["summary_text"])
    tmp.replace(out / "summary.json")
    return out


def metric_names() -> tuple[list[str], list[str]]:
    """The names of summary.json's metrics and counters (from a one-tick run)."""
    r = run(duration=1e-3, paper=True, bus="none", trace=False, wait=True)
    return list(r["metrics"]), list(r["counters"])


__all__ = ["run", "run_argv", "argv", "check", "validate", "param_info", "FIGURES", "trace_columns", "trace_csv_lines", "write_run_dir",
           "find_library", "library_path", "metric_names", "SilError", "SilConfigError",
           "SilIOError", "SilBusyError", "BUSES", "EXIT_OK", "EXIT_IO", "EXIT_CONFIG",
           "EXIT_FAULT"]
