"""epac-campaign's runner: the SIL runs of a campaign, in this process or on Dask.

The runs go through the in-process SIL binding (epac_tools.sil), on Dask
distributed: a LocalCluster of worker processes on this machine by default,
or an existing cluster (--scheduler tcp://HOST:PORT), or none (workers=0).
Every outcome of a run is a row (run_one): a refused configuration, an I/O
error, an exception, a worker process that died ("crashed"). The rows go to
campaign_store's checkpoints as they come, a progress bar or line shows how
far the campaign is, and SIGTERM stops it as Ctrl-C does (the finished rows
saved; a rerun resumes).
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import pathlib
import shlex
import signal
import sys
import time
from typing import Callable, Iterator, Sequence

from . import sil
from .campaign_spec import Campaign, CampaignError, expand
from .campaign_store import discard, done_runs, merge, remove_stale_parts, write_part

#: Dask settings of the LocalCluster's workers: no statistical profiler (a
#: sample every 10 ms costs CPU the runs would use; a campaign's tasks are
#: all the same function)
LOCAL_WORKER_CONFIG = {"distributed.worker.profile.enabled": False}

__all__ = ["LOCAL_WORKER_CONFIG", "RunStats", "run_one", "run_chunk", "run_campaign",
           "sigterm_interrupts"]


# --------------------------------------------------------------------------
# running one chunk of runs (on a worker)

def run_one(kwargs: dict, row: dict, metrics: Sequence[str], kinds: dict) -> dict:
    """One run -> its row. Every outcome is a row: a config error, an I/O
    error or an exception in the binding is a status, never a lost row."""
    out = dict(row)
    try:
        args = sil.argv(**kwargs)
        out["argv"] = shlex.join(["epac-sil", *args])
        r = sil.run(**kwargs, trace=False, wait=True)
        out["status"] = r["status"]
        out["exit_status"] = int(r["exit_status"])
        out["reason"] = r["reason"]
        out["first_fault_t_s"] = r["summary"]["outcome"]["first_fault_t_s"]
        for m in metrics:
            out[m] = r[kinds[m]][m]
    except sil.SilConfigError as exc:
        out.update(status="config-error", exit_status=sil.EXIT_CONFIG, reason=str(exc))
    except sil.SilError as exc:
        out.update(status="io-error", exit_status=sil.EXIT_IO, reason=str(exc))
    except Exception as exc:   # noqa: BLE001 - a campaign never loses a row
        out.update(status="error", exit_status=-1, reason=f"{type(exc).__name__}: {exc}")
    out.setdefault("argv", "")
    for m in metrics:
        out.setdefault(m, None)
    out.setdefault("first_fault_t_s", None)
    return out


def run_chunk(items: list, metrics: Sequence[str], kinds: dict) -> tuple[list, float, float]:
    """Runs [(index, kwargs, row), ...] -> (rows, wall seconds and CPU seconds
    of this thread spent in the runs)."""
    rows = []
    t0, c0 = time.perf_counter(), time.thread_time()
    for i, kwargs, row in items:
        r = run_one(kwargs, row, metrics, kinds)
        r["run"] = i
        rows.append(r)
    return rows, time.perf_counter() - t0, time.thread_time() - c0


def _crashed_row(c: Campaign, item: tuple[int, dict, dict], exc: BaseException) -> dict:
    """The row of a run whose worker process died running it."""
    i, kwargs, row = item
    r = dict(row)
    r.update(run=i, status="crashed", exit_status=-1,
             reason=f"the worker process died running it ({type(exc).__name__})",
             first_fault_t_s=None, argv=shlex.join(["epac-sil", *sil.argv(**kwargs)]))
    for m in c.metrics:
        r[m] = None
    return r


# --------------------------------------------------------------------------
# progress, checkpoints, signals

class _Progress:
    """tqdm on a terminal; otherwise a plain line now and then (log files)."""

    def __init__(self, total: int, done: int, quiet: bool):
        self.total, self.done, self.quiet = total, done, quiet
        self.bar = None
        self.t0 = time.monotonic()
        self.last = 0.0
        self.start_done = done
        if not quiet and sys.stderr.isatty():
            from tqdm import tqdm
            self.bar = tqdm(total=total, initial=done, unit="run", file=sys.stderr,
                            dynamic_ncols=True, smoothing=0.05)

    def start(self) -> None:
        """The runs start now (after the cluster's start-up)."""
        self.t0 = time.monotonic()
        if self.bar is not None:
            self.bar.reset(total=self.total)
            self.bar.update(self.done)

    def update(self, n: int, bad: int) -> None:
        self.done += n
        if self.bar is not None:
            self.bar.update(n)
            if bad:
                self.bar.set_postfix(not_ok=bad, refresh=False)
            return
        now = time.monotonic()
        if not self.quiet and (now - self.last > 30.0 or self.done == self.total):
            self.last = now
            rate = (self.done - self.start_done) / max(now - self.t0, 1e-9)
            eta = (self.total - self.done) / rate if rate > 0 else math.inf
            print(f"epac-campaign: {self.done}/{self.total} runs "
                  f"({100.0 * self.done / max(self.total, 1):.0f} %), {rate:.1f} runs/s, "
                  f"{bad} not ok, eta {eta:.0f} s", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


@dataclasses.dataclass
class RunStats:
    """What a campaign run did (printed at the end; the benchmark reads it)."""
    total: int = 0            # runs in the campaign
    planned: int = 0          # runs of this invocation (after --limit and resume)
    skipped: int = 0          # already done
    ran: int = 0              # rows produced now
    not_ok: int = 0           # of which status != ok
    wall_s: float = 0.0       # wall time of the runs (cluster start excluded)
    compute_s: float = 0.0    # time inside the runs, summed over workers
    compute_cpu_s: float = 0.0  # CPU time of the runs' threads, summed
    workers: int = 0          # worker processes (0 = this process)
    rows: int = 0             # rows in the output at the end


class _Collector:
    """The rows as they come back: counted in the stats and the progress, kept
    until the next checkpoint (a part file every checkpoint_s seconds)."""

    def __init__(self, c: Campaign, out: pathlib.Path, stats: RunStats, progress: _Progress,
                 checkpoint_s: float):
        self.c, self.out, self.stats, self.progress = c, out, stats, progress
        self.checkpoint_s = checkpoint_s
        self.pending: list = []
        self.last_flush = time.monotonic()

    def __call__(self, rows: list, seconds: float, cpu_s: float = 0.0) -> None:
        """run_chunk's result: (rows, wall seconds, CPU seconds)."""
        stats = self.stats
        self.pending.extend(rows)
        stats.ran += len(rows)
        stats.compute_s += seconds
        stats.compute_cpu_s += cpu_s
        stats.not_ok += sum(1 for r in rows if r["status"] != "ok")
        self.progress.update(len(rows), stats.not_ok)
        if time.monotonic() - self.last_flush >= self.checkpoint_s:
            self.flush()

    def flush(self) -> None:
        """A checkpoint of the rows kept so far (none: nothing written)."""
        if self.pending:
            write_part(self.c, self.out, self.pending)
            self.pending.clear()
            _pause_hook(self.stats.ran + self.stats.skipped)
        self.last_flush = time.monotonic()


def _pause_hook(done_rows: int) -> None:
    """Tests: EPAC_CAMPAIGN_TEST_PAUSE=N stops here (forever, until killed)
    once N rows are checkpointed, to kill a campaign at a known point."""
    n = os.environ.get("EPAC_CAMPAIGN_TEST_PAUSE")
    if n and done_rows >= int(n):
        print(f"epac-campaign: test pause after {done_rows} rows", file=sys.stderr, flush=True)
        while True:
            time.sleep(3600)


def _sigterm(signum, frame):   # SIGTERM: save what is done, as Ctrl-C does
    raise KeyboardInterrupt


@contextlib.contextmanager
def sigterm_interrupts() -> Iterator[None]:
    """Within: SIGTERM raises KeyboardInterrupt (run_campaign then saves the
    finished rows, as on Ctrl-C); the previous handler is back after."""
    previous = signal.signal(signal.SIGTERM, _sigterm)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


# --------------------------------------------------------------------------
# the runner

def _chunks(items: list, size: int) -> list[list]:
    return [items[k:k + size] for k in range(0, len(items), size)]


def run_campaign(c: Campaign, out: pathlib.Path, *, workers: int | None = None,
                 scheduler: str | None = None, limit: int | None = None,
                 chunk: int | None = None, restart: bool = False, quiet: bool = False,
                 checkpoint_s: float = 10.0, client=None) -> RunStats:
    """Run what is not done yet of c (the first `limit` runs) into out.

    workers=0 runs in this process without Dask; otherwise a LocalCluster of
    `workers` processes (default: the CPU count) with one thread each, or
    the cluster at `scheduler`, or `client`."""
    out = pathlib.Path(out)
    stats = RunStats(total=c.total)
    if restart:
        discard(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_parts(out)
    done = done_runs(c, out)
    n = c.total if limit is None else min(limit, c.total)
    todo = [i for i in range(n) if i not in done]
    stats.planned, stats.skipped = len(todo), n - len(todo)
    if not todo:
        stats.rows = merge(c, out)
        return stats
    items = expand(c, todo)
    progress = _Progress(n, n - len(todo), quiet)
    collect = _Collector(c, out, stats, progress, checkpoint_s)

    interrupted = False
    try:
        if workers == 0 and scheduler is None and client is None:
            stats.workers = 0
            stats.wall_s = _run_local(c, items, collect, chunk)
        else:
            stats.workers, stats.wall_s = _run_dask(c, items, collect, workers, scheduler,
                                                   chunk, client, quiet, progress.start)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        progress.close()
        collect.flush()
    if interrupted:
        raise KeyboardInterrupt
    stats.rows = merge(c, out)
    return stats


def _run_local(c: Campaign, items: list, collect: _Collector, chunk: int | None) -> float:
    """The runs in this process, `chunk` (default 16) at a time; their wall seconds."""
    size = chunk or 16
    t0 = time.perf_counter()
    for part in _chunks(items, size):
        collect(*run_chunk(part, c.metrics, c.metric_kind))
    return time.perf_counter() - t0


def _run_dask(c: Campaign, items: list, collect: _Collector, workers: int | None,
              scheduler: str | None, chunk: int | None, client, quiet: bool,
              started: Callable[[], None]) -> tuple[int, float]:
    """The runs on Dask (client, else the cluster at scheduler, else a
    LocalCluster of `workers` processes): (worker processes, wall seconds of
    the runs). A chunk whose worker died is run again one run per task, to
    find the run that kills it: that one is a "crashed" row."""
    from distributed import as_completed
    from distributed.client import FutureCancelledError
    from distributed.scheduler import KilledWorker

    cluster = None
    own_client = client is None
    if own_client:
        client, cluster = _connect(workers, scheduler)
    try:
        nproc = _cluster_processes(client, quiet)
        size = chunk or max(1, min(64, math.ceil(len(items) / (8 * max(nproc, 1)))))
        started()
        t0 = time.perf_counter()
        futures = {}
        for part in _chunks(items, size):
            fut = client.submit(run_chunk, part, c.metrics, c.metric_kind, pure=False)
            futures[fut] = part
        ac = as_completed(futures)
        for fut in ac:
            part = futures.pop(fut)
            try:
                collect(*fut.result())
            except (KilledWorker, FutureCancelledError, OSError) as exc:
                if len(part) > 1:   # find the run that kills its worker: one by one
                    for one in _chunks(part, 1):
                        f1 = client.submit(run_chunk, one, c.metrics, c.metric_kind,
                                           pure=False)
                        futures[f1] = one
                        ac.add(f1)
                else:
                    collect([_crashed_row(c, part[0], exc)], 0.0)
        return nproc, time.perf_counter() - t0
    finally:
        if own_client:
            client.close()
        if cluster is not None:
            cluster.close()


def _connect(workers: int | None, scheduler: str | None) -> tuple:
    """A Dask client of the cluster at scheduler, else of a new LocalCluster
    of `workers` processes (default: the CPU count), one thread each:
    (client, the LocalCluster or None)."""
    import logging

    import dask
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            return Client(scheduler, timeout="20s"), None
        except (OSError, TimeoutError) as exc:
            raise CampaignError(f"--scheduler {scheduler}: cannot connect ({exc})") \
                from None
    n = workers if workers else (os.cpu_count() or 1)
    # the workers' own log stays quiet: what goes wrong in a run comes
    # back as its row, a lost worker as "crashed" rows; their shutdown
    # races (a heartbeat to a scheduler already closed) are no news
    with dask.config.set(LOCAL_WORKER_CONFIG):   # the nannies pass it on
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=logging.CRITICAL)
    return Client(cluster), cluster


def _cluster_processes(client, quiet: bool) -> int:
    """The cluster's worker processes (waiting for the first one); a note on
    stderr when they have more threads than processes."""
    info = client.scheduler_info()["workers"]
    if not info:
        client.wait_for_workers(1, timeout=60)
        info = client.scheduler_info()["workers"]
    nproc = len(info)
    threads = sum(w.get("nthreads", 1) for w in info.values())
    if threads > nproc and not quiet:
        print(f"epac-campaign: note: the cluster's {nproc} workers have {threads} "
              "threads; a process runs one simulation at a time (the SIL's HAL port is "
              "process-global), so the runs on each worker queue up: start workers "
              "with --nthreads 1 (dask worker ... --nworkers N --nthreads 1)",
              file=sys.stderr)
    return nproc
