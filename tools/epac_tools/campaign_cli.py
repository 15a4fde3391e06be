"""epac-campaign's command line: run, report, plot, list.

`run` reads the campaign (campaign_spec), runs it (campaign_execute) into
the results file (campaign_store) and keeps the worst runs' traces;
`report` and `plot` are campaignplot's. The console script epac-campaign
is main() (through epac_tools.campaign, which re-exports it).
"""

from __future__ import annotations

import argparse
import math
import pathlib
import sys
from typing import Sequence

from . import sil
from .campaign_execute import RunStats, run_campaign, sigterm_interrupts
from .campaign_spec import CAMPAIGN_DIR, Campaign, CampaignError, load
from .campaign_store import keep_traces, parts_dir
from .cli import EXIT_BAD_INPUT, EXIT_OK, BadInput

EXIT_INTERRUPTED = 130

__all__ = ["HELP", "EXIT_INTERRUPTED", "build_parser", "main"]

HELP = """\
Campaigns: sweeps and Monte Carlo runs of the epac SIL, in-process, on Dask.

  epac-campaign run FILE -o OUT.parquet [--workers N] [--scheduler ADDR] [--limit N]
  epac-campaign report OUT.parquet [--json PATH]
  epac-campaign plot OUT.parquet -o DIR [--worst N]
  epac-campaign list

FILE is a campaign TOML file or the name of a built-in one (robustness,
gains, rate: tools/campaigns/). `run` writes one Parquet row per run: the
run's number, draw and axis values, seed, status (ok, fault, config-error,
io-error, error, crashed), exit_status (epac-sil's), reason, the metrics
kept (summary.json's names and units) and argv (the epac-sil command line of
the same run). Rerunning the same command resumes: finished rows are kept
(checkpointed in OUT.parquet.parts/ as they come), only the missing ones
run. The traces of the worst runs (campaign.keep_traces) go to OUT.traces/.

Exit status: 0 done (runs that faulted are rows, not errors); 2 bad input
(the message names the file and key); 130 interrupted (rerun to resume).
"""


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="epac-campaign", description=HELP,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    _add_run_parser(sub)
    rep = sub.add_parser("report", help="summarise a results file")
    rep.add_argument("results", help="OUT.parquet of epac-campaign run")
    rep.add_argument("--json", default=None, help="also write the figures as JSON (- = stdout)")
    rep.add_argument("--worst", type=int, default=5, help="list the N worst runs (default 5)")
    pl = sub.add_parser("plot", help="figures of a results file")
    pl.add_argument("results", help="OUT.parquet of epac-campaign run")
    pl.add_argument("-o", "--out", required=True, help="folder for the PNG figures")
    pl.add_argument("--worst", type=int, default=None,
                    help="re-run the N worst runs and plot them with epac-log plot "
                    "(default: campaign.keep_traces, at least 1)")
    pl.add_argument("--metric", action="append", default=None,
                    help="metric(s) to plot (default: all kept; repeatable)")
    pl.add_argument("--agg", choices=("worst", "median", "best"), default="worst",
                    help="heat maps: a cell's value over the other axes and draws "
                    "(default worst: the largest)")
    sub.add_parser("list", help="the built-in campaigns")
    return p


def _add_run_parser(sub) -> None:
    """The `run` sub-command's options."""
    r = sub.add_parser("run", help="run a campaign into a Parquet file",
                       description="Run (or resume) a campaign. Runs are deterministic: "
                       "the same file gives the same rows, in any worker order.")
    r.add_argument("file", help="campaign TOML file, or a built-in name (robustness, gains, rate)")
    r.add_argument("-o", "--out", required=True, help="results, Parquet (OUT.parquet)")
    r.add_argument("--workers", type=int, default=None,
                   help="LocalCluster worker processes (default: the CPU count; "
                   "0 = no Dask, in this process)")
    r.add_argument("--scheduler", default=None,
                   help="an existing Dask cluster, tcp://HOST:PORT (its workers need "
                   "epac_tools and the SIL library; --nthreads 1 each)")
    r.add_argument("--limit", type=int, default=None, help="run only the first N rows")
    r.add_argument("--chunk", type=int, default=None,
                   help="runs per Dask task (default: about 8 tasks per worker, at most 64)")
    r.add_argument("--checkpoint", type=float, default=10.0,
                   help="seconds between checkpoints of finished rows (default 10)")
    r.add_argument("--restart", action="store_true",
                   help="discard the rows OUT already holds and start over")
    r.add_argument("--no-traces", action="store_true",
                   help="do not keep the worst runs' traces (campaign.keep_traces)")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress bar or summary")


def _print_stats(c: Campaign, out: pathlib.Path, s: RunStats) -> None:
    n = s.skipped + s.planned
    print(f"epac-campaign: {c.name}: {s.rows} of {c.total} rows in {out}"
          f" ({s.skipped} already done, {s.ran} run now, {s.not_ok} of them not ok)")
    if s.ran:
        where = f"{s.workers} worker process{'es' if s.workers != 1 else ''}" \
            if s.workers else "this process"
        share = s.compute_s / (s.wall_s * max(s.workers, 1)) if s.wall_s > 0 else math.nan
        print(f"  {s.ran / s.wall_s:.1f} runs/s on {where}; time in the runs "
              f"{100.0 * share:.0f} % of the workers' wall time")
    if n < c.total:
        print(f"  --limit: {c.total - n} runs not run yet (rerun without --limit to finish)")


def _list_main() -> int:
    """`list`: the built-in campaigns, one line each."""
    for p in sorted(CAMPAIGN_DIR.glob("*.toml")):
        c = load(p)
        print(f"{c.name:12s} {c.total:7d} runs  {c.description}")
    return EXIT_OK


def _run_main(args: argparse.Namespace) -> int:
    """`run`: the campaign into its results file, then the worst runs' traces."""
    if args.workers is not None and args.workers < 0:
        raise CampaignError("--workers must be >= 0")
    if args.limit is not None and args.limit < 0:
        raise CampaignError("--limit must be >= 0")
    if args.chunk is not None and args.chunk < 1:
        raise CampaignError("--chunk must be >= 1")
    if not args.checkpoint > 0:
        raise CampaignError("--checkpoint must be > 0 s")
    c = load(args.file)
    out = pathlib.Path(args.out)
    with sigterm_interrupts():
        try:
            s = run_campaign(c, out, workers=args.workers, scheduler=args.scheduler,
                             limit=args.limit, chunk=args.chunk, restart=args.restart,
                             quiet=args.quiet, checkpoint_s=args.checkpoint)
        except KeyboardInterrupt:
            print(f"epac-campaign: interrupted; the finished rows are saved in "
                  f"{parts_dir(out)}: rerun the same command to resume", file=sys.stderr)
            return EXIT_INTERRUPTED
    if not args.quiet:
        _print_stats(c, out, s)
    if not args.no_traces:
        keep_traces(c, out, quiet=args.quiet)
    return EXIT_OK


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.command == "list":
            return _list_main()
        if args.command == "run":
            return _run_main(args)
        from . import campaignplot
        if args.command == "report":
            return campaignplot.report_main(args)
        return campaignplot.plot_main(args)
    except (BadInput, sil.SilError, OSError) as exc:   # OSError names its file
        print(f"epac-campaign: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:
        return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
