"""epac-campaign: sweeps and Monte Carlo runs of the SIL as one command, on Dask.

A campaign is a TOML file (tools/campaigns/*.toml are examples and the
built-in campaigns; see tools/README.md for the format): a base run, grid
axes and random axes, the metrics to keep. Every run is one row of a Parquet
file with its parameters, its status and its metrics. The runs go through
the in-process SIL binding (epac_tools.sil), on Dask distributed: a
LocalCluster of worker processes on this machine by default, or an existing
cluster (--scheduler tcp://HOST:PORT).

Which draw at which grid point run i is, and why the same file gives the
same rows in any order on any machine: campaign_spec's docstring.

Resumable: finished rows are checkpointed next to the output as they come
(OUT.parquet.parts/); a rerun of the same command skips them; the end merges
everything into OUT, sorted by run. A killed campaign loses only the runs
in flight.

The code is in four modules; this one re-exports their public names (the
console script epac-campaign is main(), and ``from epac_tools import
campaign`` keeps working):

- campaign_spec: the campaign file (format, checks, CampaignError) and its runs;
- campaign_store: the results (Parquet rows, checkpoints, metadata, the
  worst rows and their traces);
- campaign_execute: the runs, in this process or on Dask, progress, SIGTERM;
- campaign_cli: the command line (run, report, plot, list).
"""

from __future__ import annotations

import sys

from .campaign_cli import EXIT_INTERRUPTED, HELP, build_parser, main
from .campaign_execute import LOCAL_WORKER_CONFIG, RunStats, run_campaign, run_chunk, run_one
from .campaign_spec import (CAMPAIGN_DIR, MODEL_NAMES, POLES, RUN_KEYS, RUN_NUMERIC,
                            STATUS_COLUMNS, STATUSES, Campaign, CampaignError, GridAxis,
                            RandomAxis, draw_seed, draw_value, expand, load, resolve_file)
from .campaign_store import (METADATA_KEY, keep_traces, parts_dir, read_meta, rerun_row,
                             traces_dir, worst_rows)

__all__ = [
    # campaign_spec
    "CAMPAIGN_DIR", "RUN_KEYS", "RUN_NUMERIC", "POLES", "MODEL_NAMES", "STATUS_COLUMNS",
    "STATUSES", "CampaignError", "GridAxis", "RandomAxis", "Campaign", "draw_value",
    "draw_seed", "expand", "resolve_file", "load",
    # campaign_store
    "METADATA_KEY", "parts_dir", "traces_dir", "read_meta", "worst_rows", "rerun_row",
    "keep_traces",
    # campaign_execute
    "LOCAL_WORKER_CONFIG", "RunStats", "run_one", "run_chunk", "run_campaign",
    # campaign_cli
    "HELP", "EXIT_INTERRUPTED", "build_parser", "main",
]


if __name__ == "__main__":
    sys.exit(main())
