"""The robust mode's Monte Carlo against the paper's: one seeded command.

Runs ``build/bin/epac-mc`` (the C Monte Carlo of the closed loop, see
``sil/sil_mc.h``) in at most two shards under ``nice``, merges their CSV
rows, prints the distribution of the RMS tracking error per mode (median,
p95, max, nearest-rank), the runs whose estimates left their physical
bounds, faulted or diverged, and writes a CDF figure with every mode on one
plot.  The same seed gives the same plants, the same noise and the same
numbers, whatever the number of shards.

Usage: ``tools/mc-robust [--runs N] [--seed S] [--jobs J] [--out DIR]
[--check] [-- EPAC_MC_OPTIONS...]``; ``tools/mc-robust --help`` explains.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from .cli import EXIT_BAD_INPUT, EXIT_CHECK_FAILED, EXIT_OK, BadInput

PROG = "mc-robust"
REPO = Path(__file__).resolve().parents[2]
DEFAULT_MC = REPO / "build" / "bin" / "epac-mc"

# The Monte Carlo: the paper's sine, +/-30 % on six parameters, an
# encoder of 1e-6 m with 1e-3 m/s noise.  The robust mode learns from the
# SIL's port that this velocity is an encoder's mean over the period
# (rob_vel_avg 2, auto, the default; epac_hal_encoder_velocity_is_mean).
DEFAULT_MC_ARGS = ["--scenario", "sine", "--spread", "0.3", "--res", "1e-6",
                   "--noise", "1e-3"]

# --check: the goals for the robust mode
CHECK_P95_M_PER_S = 0.02

COLUMNS = ("mode", "index", "m", "sigma0", "sigma1", "sigma2", "fc", "fs",
           "rms_m_per_s", "max_m_per_s", "alpha_min", "alpha_max", "alpha_final",
           "m_hat", "sigma0_hat", "fc_hat", "sigma1_hat", "sigma2_hat", "ticks",
           "ticks_out_of_bounds", "faults", "saturations", "diverged")


def nearest_rank(sorted_x: np.ndarray, p: float) -> float:
    """Nearest-rank percentile: the ceil(p/100 N)-th smallest (epac-mc's)."""
    n = len(sorted_x)
    if n == 0:
        return math.nan
    k = min(max(int(math.ceil(p / 100.0 * n)), 1), n)
    return float(sorted_x[k - 1])


class ModeStats:
    """What the table needs of one mode, accumulated row by row."""

    def __init__(self) -> None:
        self.rms: list[float] = []     # one float per run (not the log)
        self.mass: list[float] = []
        self.out_of_bounds = 0
        self.end_out = 0
        self.faults = 0
        self.diverged = 0
        self.clipped = 0
        self.alpha_lo = math.inf
        self.alpha_hi = -math.inf

    def add(self, row: dict, where: str) -> None:
        try:
            rms = float(row["rms_m_per_s"])
            diverged = int(row["diverged"]) != 0
            self.rms.append(math.inf if diverged or not math.isfinite(rms) else rms)
            self.mass.append(float(row["m"]))
            self.out_of_bounds += int(row["ticks_out_of_bounds"]) > 0
            a_end = float(row["alpha_final"])
            self.end_out += not (0.0 <= a_end <= 1.0)
            self.faults += int(row["faults"]) > 0
            self.diverged += diverged
            self.clipped += int(row["saturations"]) > 0
            self.alpha_lo = min(self.alpha_lo, float(row["alpha_min"]))
            self.alpha_hi = max(self.alpha_hi, float(row["alpha_max"]))
        except (KeyError, TypeError, ValueError) as exc:
            raise BadInput(f"{where}: bad row ({exc})") from None

    def summary(self) -> dict:
        x = np.sort(np.asarray(self.rms, dtype=float))
        m = np.asarray(self.mass, dtype=float)
        r = np.asarray(self.rms, dtype=float)
        near = np.sort(r[(m >= 0.9) & (m <= 1.1)])
        light = np.sort(r[m <= 0.8])
        return {"runs": len(x), "rms_median_m_per_s": nearest_rank(x, 50.0),
                "rms_p95_m_per_s": nearest_rank(x, 95.0),
                "rms_max_m_per_s": float(x[-1]) if len(x) else math.nan,
                "runs_out_of_bounds": self.out_of_bounds,
                "runs_alpha_final_out": self.end_out,
                "runs_faulted": self.faults, "runs_diverged": self.diverged,
                "runs_clipped": self.clipped,
                "alpha_min": self.alpha_lo, "alpha_max": self.alpha_hi,
                "rms_median_mass_0p9_1p1": nearest_rank(near, 50.0),
                "rms_median_mass_0p7_0p8": nearest_rank(light, 50.0)}


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=PROG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description=(
            "Seeded Monte Carlo of the epac closed loop, every mode on the same "
            "plants.\n\nEach run draws the plant's m, sigma0, sigma1, sigma2, fc, fs "
            "uniformly within +/-30 %\nof the firmware's model (independently), "
            "runs the paper's sine 10 sin(10 t) m/s for\n10 s at 1 kHz with an "
            "encoder of 1e-6 m and 1e-3 m/s noise, and records the RMS of\nv - v_d "
            "[m/s] over t >= 1 s, whether an estimate left its physical bounds at "
            "any tick\n(alpha outside [0, 1]; robust: a parameter outside its box "
            "or |zhat| above the largest\nz_ss), faults and divergence.  Defaults "
            "passed to epac-mc:\n  " + " ".join(DEFAULT_MC_ARGS) + "\n"
            "Anything after '--' is passed to epac-mc as well (later options win; "
            "see epac-mc --help),\ne.g. -- --mode robust --set rob_vel_avg=0."),
        epilog=(
            "outputs in --out DIR: runs.csv (one row per run and mode, the columns "
            "of epac-mc --csv),\nsummary.json (the table's figures per mode, RMS in "
            "m/s), mc-cdf.png (CDF of the RMS,\nevery mode on one log-x plot).\n"
            "exit status: 0 done (with --check: the robust goals met), 1 a check "
            "failed or epac-mc\nfailed, 2 bad input"))
    p.add_argument("--runs", type=int, default=1000, help="plants (default 1000)")
    p.add_argument("--seed", type=int, default=1, help="seed of the draws and noise (default 1)")
    p.add_argument("--jobs", type=int, default=2,
                   help="parallel epac-mc processes, 1 or 2 (default 2, each under nice -n 10)")
    p.add_argument("--out", type=Path, default=Path("build/mc"),
                   help="output folder (default build/mc)")
    p.add_argument("--epac-mc", type=Path, default=DEFAULT_MC,
                   help=f"the epac-mc binary (default {DEFAULT_MC})")
    p.add_argument("--check", action="store_true",
                   help=f"exit 1 unless the robust mode's p95 RMS <= {CHECK_P95_M_PER_S} "
                        "m/s and no robust run left its bounds, faulted or diverged")
    p.add_argument("--no-plot", action="store_true", help="skip the figure")
    p.add_argument("mc_args", nargs=argparse.REMAINDER,
                   help="after '--': more epac-mc options")
    return p


def run_shards(binary: Path, runs: int, seed: int, jobs: int, out: Path,
               extra: list[str]) -> list[tuple[Path, str]]:
    """Start the shards, wait; returns (csv path, stdout) per shard."""
    per = [runs // jobs + (1 if i < runs % jobs else 0) for i in range(jobs)]
    procs = []
    first = 0
    for i, n in enumerate(per):
        if n == 0:
            continue
        path = out / f"shard-{i}.csv"
        cmd = ["nice", "-n", "10", str(binary), "--runs", str(n), "--first", str(first),
               "--seed", str(seed), *DEFAULT_MC_ARGS, *extra, "--csv", str(path)]
        procs.append((path, cmd, subprocess.Popen(cmd, stdout=subprocess.PIPE,
                                                  stderr=subprocess.PIPE, text=True)))
        first += n
    results = []
    failed = None
    for path, cmd, proc in procs:
        stdout, stderr = proc.communicate()
        if proc.returncode != 0 and failed is None:
            failed = (proc.returncode, " ".join(cmd), stderr.strip())
        results.append((path, stdout))
    if failed is not None:
        code, cmd, err = failed
        kind = BadInput if code == 2 else RuntimeError
        raise kind(f"epac-mc exited {code}: {err or '(no message)'}\n  command: {cmd}")
    return results


def merge(shards: list[tuple[Path, str]], out_csv: Path) -> dict[str, ModeStats]:
    """Stream the shard CSVs into out_csv (sorted by index within a mode)."""
    stats: dict[str, ModeStats] = {}
    with open(out_csv, "w", newline="", encoding="utf-8") as fo:
        writer = csv.writer(fo)
        writer.writerow(COLUMNS)
        for path, _ in shards:
            with open(path, newline="", encoding="utf-8") as fi:
                reader = csv.DictReader(fi)
                if tuple(reader.fieldnames or ()) != COLUMNS:
                    raise BadInput(f"{path}:1: unexpected header {reader.fieldnames}")
                for row in reader:
                    stats.setdefault(row["mode"], ModeStats()).add(
                        row, f"{path}:{reader.line_num}")
                    writer.writerow([row[c] for c in COLUMNS])
            path.unlink()
    return stats


def format_table(stats: dict[str, ModeStats], header: str) -> str:
    lines = [header,
             f"{'mode':<9} {'runs':>5} {'rms med':>9} {'rms p95':>9} {'rms max':>9} "
             f"{'out-of-b':>8} {'end-out':>7} {'faults':>6} {'diverged':>8} "
             f"{'alpha min':>9} {'alpha max':>9} {'med m~1':>9} {'med m<0.8':>9}"]
    for mode, st in stats.items():
        s = st.summary()
        lines.append(
            f"{mode:<9} {s['runs']:>5} {s['rms_median_m_per_s']:>9.5f} "
            f"{s['rms_p95_m_per_s']:>9.5f} {s['rms_max_m_per_s']:>9.5f} "
            f"{s['runs_out_of_bounds']:>8} {s['runs_alpha_final_out']:>7} "
            f"{s['runs_faulted']:>6} {s['runs_diverged']:>8} {s['alpha_min']:>9.4f} "
            f"{s['alpha_max']:>9.4f} {s['rms_median_mass_0p9_1p1']:>9.5f} "
            f"{s['rms_median_mass_0p7_0p8']:>9.5f}")
    lines.append("rms in m/s; out-of-b: runs with an estimate outside its physical bounds "
                 "at some tick; end-out: final alpha outside [0, 1];\nmed m~1 / m<0.8: "
                 "median rms of the runs with the plant's mass factor in [0.9, 1.1] / "
                 "[0.7, 0.8]")
    return "\n".join(lines) + "\n"


def plot_cdf(stats: dict[str, ModeStats], path: Path, title: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5.4))
    for mode, st in stats.items():
        x = np.sort(np.asarray(st.rms, dtype=float))
        x = x[np.isfinite(x)]
        if len(x) == 0:
            continue
        y = np.arange(1, len(x) + 1) / len(x)
        s = st.summary()
        ax.step(x, y, where="post",
                label=f"{mode}: median {s['rms_median_m_per_s']:.4f}, "
                      f"p95 {s['rms_p95_m_per_s']:.4f}, max {s['rms_max_m_per_s']:.4f} m/s")
    ax.axvline(CHECK_P95_M_PER_S, color="k", ls="--", lw=0.8)
    ax.axhline(0.95, color="k", ls=":", lw=0.8)
    ax.annotate("goal: p95 <= 0.02 m/s", (CHECK_P95_M_PER_S, 0.3), rotation=90,
                xytext=(3, 0), textcoords="offset points", fontsize=8)
    ax.set_xscale("log")
    ax.set_xlabel("RMS of v - v_d over t >= 1 s [m/s]")
    ax.set_ylabel("fraction of runs")
    ax.set_ylim(0.0, 1.0)
    ax.grid(True, which="both", alpha=0.3)
    ax.set_title(title, fontsize=9)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=1, fontsize=8,
              frameon=False)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(argv: list[str] | None = None) -> int:
    """The CLI, returning the exit status (for tests)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code) if exc.code is not None else EXIT_OK
    extra = list(args.mc_args)
    if extra and extra[0] == "--":
        extra = extra[1:]
    try:
        if not 1 <= args.runs <= 1_000_000:
            raise BadInput(f"--runs must lie in [1, 1000000], got {args.runs}")
        if args.seed < 0:
            raise BadInput(f"--seed must be >= 0, got {args.seed}")
        if args.jobs not in (1, 2):
            raise BadInput(f"--jobs must be 1 or 2 (the machines are shared), got {args.jobs}")
        if not os.access(args.epac_mc, os.X_OK):
            raise BadInput(f"{args.epac_mc}: missing or not executable (run `make` first)")
        try:
            args.out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise BadInput(f"--out {args.out}: {exc.strerror}") from None
        shards = run_shards(args.epac_mc, args.runs, args.seed, args.jobs, args.out, extra)
        stats = merge(shards, args.out / "runs.csv")
    except BadInput as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except (RuntimeError, OSError) as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return EXIT_CHECK_FAILED
    header = (f"{PROG}: {args.runs} plants (seed {args.seed}, {args.jobs} shard(s)), "
              f"epac-mc {' '.join(DEFAULT_MC_ARGS + extra)}")
    sys.stdout.write(format_table(stats, header))
    doc = {"header": header, "seed": args.seed, "runs": args.runs,
           "epac_mc_args": DEFAULT_MC_ARGS + extra,
           "modes": {m: st.summary() for m, st in stats.items()}}
    with open(args.out / "summary.json", "w", encoding="utf-8") as fh:
        json.dump(doc, fh, indent=2, allow_nan=True)
        fh.write("\n")
    if not args.no_plot:
        plot_cdf(stats, args.out / "mc-cdf.png",
                 f"epac Monte Carlo, {args.runs} plants within ±30 % (seed {args.seed}), "
                 "paper's sine, encoder 1e-6 m + 1e-3 m/s noise")
    print(f"{PROG}: wrote {args.out}/runs.csv, summary.json"
          + ("" if args.no_plot else ", mc-cdf.png"))
    if args.check:
        rob = stats.get("robust")
        if rob is None:
            print(f"{PROG}: check FAILED: no robust runs", file=sys.stderr)
            return EXIT_CHECK_FAILED
        s = rob.summary()
        problems = []
        if not s["rms_p95_m_per_s"] <= CHECK_P95_M_PER_S:
            problems.append(f"p95 {s['rms_p95_m_per_s']:.5f} > {CHECK_P95_M_PER_S} m/s")
        for key in ("runs_out_of_bounds", "runs_faulted", "runs_diverged"):
            if s[key]:
                problems.append(f"{key} = {s[key]}")
        if problems:
            print(f"{PROG}: check FAILED: " + "; ".join(problems), file=sys.stderr)
            return EXIT_CHECK_FAILED
        print(f"{PROG}: check passed (robust p95 <= {CHECK_P95_M_PER_S} m/s, no run out of "
              "bounds, faulted or diverged)")
    return EXIT_OK


def main() -> None:
    sys.exit(run())


if __name__ == "__main__":
    main()
