"""epac-campaign: campaign files (errors name the key), deterministic runs,
the same rows serially, on a LocalCluster of 2 worker processes and on an
existing cluster (a `dask scheduler` and `dask worker` started here), resume
after a killed campaign, report and plot.

The campaign is small (36 runs of 2 s: refused, faulted and ok runs); no
assertion depends on speed: the killed campaign is killed at a known point
(EPAC_CAMPAIGN_TEST_PAUSE), not after a time.
"""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from epac_tools import campaign

ROOT = Path(__file__).resolve().parents[2]
VENV_BIN = Path(sys.executable).parent

TINY = """\
[campaign]
name = "tiny"
seed = 3
samples = 3
seed_per_draw = true
metrics = ["rms_err_m_per_s", "max_err_m_per_s", "saturations", "alpha_hat_final"]
keep_traces = 1

[base]
scenario = "sine"
paper = true
duration = 2
bus = "none"

[base.params]
"metrics.t_start" = 0.5

[[grid]]
name = "mode"
values = ["adaptive", "none"]

[[grid]]
name = "k"                 # 1600: refused (k dt > 1)
values = [100, 900, 1600]

[[grid]]
name = "plant.m"           # 2 kg with k = 900: the state goes non-finite
values = [10, 2]

[[random]]
name = "plant.sigma0"
relative = 20

[[random]]
name = "sensor.noise"
uniform = [0, 1e-3]
"""


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    d = tmp_path_factory.mktemp("campaign")
    p = d / "tiny.toml"
    p.write_text(TINY)
    return p


@pytest.fixture(scope="module")
def serial(tiny, tmp_path_factory):
    """The reference: the tiny campaign run in this process, without Dask."""
    out = tmp_path_factory.mktemp("serial") / "serial.parquet"
    c = campaign.load(tiny)
    s = campaign.run_campaign(c, out, workers=0, quiet=True)
    assert s.rows == s.ran == c.total == 36
    return pq.read_table(out).to_pylist()


def rows(path):
    return pq.read_table(path).to_pylist()


def cli(*args):
    """The epac-campaign console script, as a separate process."""
    return subprocess.run([str(VENV_BIN / "epac-campaign"), *map(str, args)],
                          capture_output=True, text=True)


class Done:
    def __init__(self, returncode, stdout, stderr):
        self.returncode, self.stdout, self.stderr = returncode, stdout, stderr


@pytest.fixture
def command(capsys):
    """epac-campaign's main() in this process (the same code as the console
    script, without a Python start-up per call)."""
    def call(*args):
        capsys.readouterr()
        rc = campaign.main([str(a) for a in args])
        out = capsys.readouterr()
        return Done(rc, out.out, out.err)
    return call


# ---- the campaign file ----------------------------------------------------------

def test_reference_rows_have_every_status(serial):
    st = {r["status"] for r in serial}
    assert st == {"ok", "fault", "config-error"}
    assert [r["run"] for r in serial] == list(range(36))
    for r in serial:
        if r["status"] == "config-error":
            assert r["k"] == 1600 and "'dt'" in r["reason"] and r["rms_err_m_per_s"] is None
        if r["status"] == "fault":
            assert r["plant.m"] == 2 and r["exit_status"] == 3 and "non-finite" in r["reason"]
        if r["status"] == "ok":
            assert r["exit_status"] == 0 and r["rms_err_m_per_s"] > 0
        assert r["argv"].startswith("epac-sil --paper --scenario sine --duration 2")


def test_points_are_deterministic_and_draws_shared_across_the_grid(tiny):
    a, b = campaign.load(tiny), campaign.load(tiny)
    assert a.digest == b.digest and a.total == 36 and a.grid_points == 12
    pts = [a.point(i) for i in range(a.total)]
    assert pts == [b.point(i) for i in range(b.total)]
    assert [a.point(i) for i in reversed(range(a.total))] == pts[::-1]   # any order
    for i, (kw, row) in enumerate(pts):
        assert row["draw"] == i // 12
        assert 80.0 <= kw["params"]["plant.sigma0"] <= 120.0
        assert 0.0 <= kw["params"]["sensor.noise"] <= 1e-3
        same_draw = pts[row["draw"] * 12][1]
        assert row["plant.sigma0"] == same_draw["plant.sigma0"]   # one plant per draw
        assert row["seed"] == same_draw["seed"]
    assert len({p[1]["plant.sigma0"] for p in pts}) == 3
    # first axis slowest: mode, then k, then plant.m
    assert [p[1]["mode"] for p in pts[:12]] == ["adaptive"] * 6 + ["none"] * 6
    assert [p[1]["plant.m"] for p in pts[:4]] == [10.0, 2.0, 10.0, 2.0]


BAD = [
    ('[campain]\nname = "x"\n', "unknown key 'campain'"),
    ('[campaign]\nsamplez = 3\n', "[campaign]: unknown key 'samplez'"),
    ('[base]\nscenaro = "sine"\n', "[base]: unknown key 'scenaro'"),
    ('[base]\nparams = {"plant.sigma0" = -1}\npaper = true\n', "[base]: "),
    ('[base]\nscenario = "sine"\n', "[base]: --scenario: |v_d| reaches 10 m/s"),
    ('[base]\npaper = true\n[[grid]]\nname = "plant.sigmaO"\nvalues = [1]\n',
     "grid[0].name: unknown parameter 'plant.sigmaO'"),
    ('[base]\npaper = true\n[[grid]]\nname = "k"\nvalues = []\n', "grid[0].values"),
    ('[base]\npaper = true\n[[grid]]\nname = "k"\nvalues = [1, "a"]\n',
     "grid[0].values[1]: expected a number"),
    ('[base]\npaper = true\n[[grid]]\nname = "k"\nstart = 1\nstop = 2\n',
     "grid[0]: give values = [...] or start, stop, num (missing num)"),
    ('[base]\npaper = true\n[[grid]]\nname = "mode"\nvalues = ["adaptive", "robustt"]\n',
     "grid[0].values[1]: --mode: 'robustt' is not"),
    ('[base]\npaper = true\n[[grid]]\nname = "poles"\nvalues = [[-1]]\n',
     "grid[0].values[0]: a pole pair"),
    ('[base]\npaper = true\n[[grid]]\nname = "k"\nvalues = [1]\n[[grid]]\nname = "k"\n'
     'values = [2]\n', "grid[1].name: 'k' is already an axis"),
    ('[campaign]\nsamples = 4\n[base]\npaper = true\n[[random]]\nname = "plant.m"\n'
     'relative = 30\nuniform = [1, 2]\n', "random[0]: give exactly one of"),
    ('[campaign]\nsamples = 4\n[base]\npaper = true\n[[random]]\nname = "plant.m"\n'
     'relative = 130\n', "random[0].relative: percent in (0, 100)"),
    ('[campaign]\nsamples = 4\n[base]\npaper = true\n[[random]]\nname = "mode"\n'
     'uniform = [0, 1]\n', "random[0].name: 'mode' cannot be drawn"),
    ('[campaign]\nsamples = 4\n[base]\npaper = true\n', "no [[random]] axis"),
    ('[campaign]\nmetrics = ["rms_eror"]\n[base]\npaper = true\n',
     "campaign.metrics[0]: 'rms_eror' is not in summary.json's metrics or counters"),
    ('[campaign]\nmetrics = ["rms_err_m_per_s"]\nworst_by = "max_abs_u_n"\n[base]\n'
     'paper = true\n', "campaign.worst_by: 'max_abs_u_n' is not one of campaign.metrics"),
    ('[campaign]\nkeep_traces = -1\n[base]\npaper = true\n', "campaign.keep_traces"),
    ('[campaign]\nname = "x"\nseed = \n', "not valid TOML"),
]


@pytest.mark.parametrize("text, needle", BAD, ids=[f"bad{k}" for k in range(len(BAD))])
def test_bad_campaign_file_names_the_key(text, needle, tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(campaign.CampaignError) as exc:
        campaign.load(p)
    assert str(exc.value).startswith(str(p) + ":")
    assert needle in str(exc.value)


def test_bad_campaign_file_on_the_command_line(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text('[campaign]\nname = "x"\n\n[base]\nscenaro = "sine"\n')
    proc = cli("run", p, "-o", tmp_path / "o.parquet")
    assert proc.returncode == 2
    assert f"epac-campaign: error: {p}: [base]: unknown key 'scenaro'" in proc.stderr
    assert not (tmp_path / "o.parquet").exists()
    proc = cli("run", "nosuchcampaign", "-o", tmp_path / "o.parquet")
    assert proc.returncode == 2 and "robustness" in proc.stderr   # lists the built-ins


def test_builtin_campaigns_load():
    for name in ("robustness", "gains", "rate"):
        c = campaign.load(name)
        assert c.total > 0 and c.metrics
    rob = campaign.load("robustness")
    assert [ax.name for ax in rob.grid] == ["mode"]
    assert {ax.name for ax in rob.random} == {"plant.m", "plant.sigma0", "plant.sigma1",
                                              "plant.sigma2", "plant.fc", "plant.fs"}
    assert all(ax.dist == "relative" and ax.a == 30 for ax in rob.random)
    gains = campaign.load("gains")
    poles = next(ax for ax in gains.grid if ax.name == "poles")
    # the paper's poles (4 digits) give the paper's L back (epac-gains --place)
    l1, l2 = poles.lgains[0]
    assert l1 == pytest.approx(13.96, rel=1e-3) and l2 == pytest.approx(0.6667, rel=1e-3)


# ---- running: serial, LocalCluster, an existing cluster ---------------------------

def test_local_cluster_gives_the_serial_rows(tiny, serial, tmp_path):
    out = tmp_path / "local.parquet"
    c = campaign.load(tiny)
    s = campaign.run_campaign(c, out, workers=2, chunk=3, quiet=True)
    assert s.workers == 2 and s.rows == 36
    assert rows(out) == serial
    assert not campaign.parts_dir(out).exists()


@pytest.fixture
def dask_cluster(tmp_path):
    """`dask scheduler` and `dask worker` (2 processes, 1 thread each) on
    127.0.0.1, random free ports, stopped afterwards."""
    sched_file = tmp_path / "scheduler.json"
    procs = []

    def start(*args):
        p = subprocess.Popen([str(VENV_BIN / "dask"), *args], stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL, start_new_session=True)
        procs.append(p)
        return p

    try:
        start("scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
              "--scheduler-file", str(sched_file))
        deadline = time.monotonic() + 120
        while not sched_file.exists() or not sched_file.read_text().strip():
            assert procs[0].poll() is None, "dask scheduler exited"
            assert time.monotonic() < deadline, "dask scheduler did not start"
            time.sleep(0.2)
        start("worker", "--scheduler-file", str(sched_file), "--nworkers", "2",
              "--nthreads", "1", "--host", "127.0.0.1", "--no-dashboard")
        address = json.loads(sched_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        from distributed import Client
        with Client(address, timeout="60s") as client:
            client.wait_for_workers(2, timeout=120)
        yield address
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        for p in reversed(procs):
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()


def test_existing_cluster_gives_the_serial_rows(tiny, serial, tmp_path, dask_cluster, command):
    out = tmp_path / "remote.parquet"
    proc = command("run", tiny, "-o", out, "--scheduler", dask_cluster, "--chunk", "4",
               "--no-traces")
    assert proc.returncode == 0, proc.stderr
    assert "36 of 36 rows" in proc.stdout and "on 2 worker processes" in proc.stdout
    assert rows(out) == serial


# ---- resume -----------------------------------------------------------------------

def test_resume_after_a_killed_campaign_loses_and_repeats_no_row(tiny, serial, tmp_path,
                                                                 command):
    out = tmp_path / "killed.parquet"
    p = subprocess.Popen(
        [str(VENV_BIN / "epac-campaign"), "run", str(tiny), "-o", str(out), "--workers", "2",
         "--chunk", "2", "--checkpoint", "1e-9", "--no-traces"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
        env={**os.environ, "EPAC_CAMPAIGN_TEST_PAUSE": "10"})
    try:
        for line in p.stderr:                      # wait for the known point
            if "test pause" in line:
                break
        else:
            pytest.fail(f"the campaign ended without pausing: {p.wait()}")
    finally:
        os.killpg(p.pid, signal.SIGKILL)           # the campaign, its cluster, its workers
        p.wait()
    assert not out.exists()
    saved = [r for part in campaign.parts_dir(out).glob("part-*.parquet") for r in rows(part)]
    assert 10 <= len(saved) < 36
    assert len({r["run"] for r in saved}) == len(saved)
    proc = command("run", tiny, "-o", out, "--workers", "0", "--no-traces")
    assert proc.returncode == 0, proc.stderr
    assert f"({len(saved)} already done, {36 - len(saved)} run now" in proc.stdout
    assert rows(out) == serial                     # every row once, in order
    assert not campaign.parts_dir(out).exists()
    # and again: nothing to do
    proc = command("run", tiny, "-o", out, "--workers", "0", "--no-traces")
    assert proc.returncode == 0 and "(36 already done, 0 run now" in proc.stdout
    assert rows(out) == serial


def test_limit_then_the_rest(tiny, serial, tmp_path):
    out = tmp_path / "limited.parquet"
    c = campaign.load(tiny)
    s = campaign.run_campaign(c, out, workers=0, limit=5, quiet=True)
    assert s.rows == 5 and rows(out) == serial[:5]
    s = campaign.run_campaign(c, out, workers=0, quiet=True)
    assert s.skipped == 5 and s.ran == 31 and rows(out) == serial


def test_a_changed_campaign_is_not_mixed_in(tiny, tmp_path, command):
    out = tmp_path / "changed.parquet"
    c = campaign.load(tiny)
    campaign.run_campaign(c, out, workers=0, limit=2, quiet=True)
    changed = tmp_path / "changed.toml"
    changed.write_text(TINY.replace("seed = 3", "seed = 4"))
    proc = command("run", changed, "-o", out, "--workers", "0")
    assert proc.returncode == 2
    assert f"{out}: holds rows of another campaign" in proc.stderr and "--restart" in proc.stderr
    proc = command("run", changed, "-o", out, "--workers", "0", "--restart", "--limit", "3",
                   "--no-traces")
    assert proc.returncode == 0, proc.stderr
    assert [r["run"] for r in rows(out)] == [0, 1, 2]


# ---- report and plot ---------------------------------------------------------------

def test_report_and_plot(tiny, serial, tmp_path, command):
    out = tmp_path / "r.parquet"
    c = campaign.load(tiny)
    campaign.run_campaign(c, out, workers=0, quiet=True)
    kept = campaign.keep_traces(c, out, quiet=True)
    assert len(kept) == 1 and (kept[0] / "trace.csv").exists()
    worst = campaign.worst_rows(pq.read_table(out), c.worst_by, 1)[0]
    assert worst["status"] == "fault"              # a fault is the worst

    proc = command("report", out, "--json", tmp_path / "r.json")
    assert proc.returncode == 0, proc.stderr
    assert "36 of 36 runs" in proc.stdout and "config-error 12" in proc.stdout
    rep = json.loads((tmp_path / "r.json").read_text())
    assert rep["status"] == {"ok": 18, "fault": 6, "config-error": 12}
    assert rep["worst"][0]["run"] == worst["run"]
    groups = {(g["key"]["mode"], g["key"]["k"], g["key"]["plant.m"]): g for g in rep["groups"]}
    assert len(groups) == 12 and groups[("none", 1600.0, 10.0)]["status"] == {"config-error": 3}

    figs = tmp_path / "figs"
    proc = command("plot", out, "-o", figs, "--metric", "rms_err_m_per_s", "--worst", "1")
    assert proc.returncode == 0, proc.stderr
    names = {p.name for p in figs.glob("*.png")}
    assert {"heatmap_rms_err_m_per_s_mode_k.png", "heatmap_rms_err_m_per_s_k_plant_m.png",
            "cdf_rms_err_m_per_s.png", "hist_rms_err_m_per_s.png", "overview.png"} <= names
    worst_dir = figs / "worst" / f"run-{worst['run']:06d}"
    assert (worst_dir / "trace.csv").exists()
    assert {"velocity.png", "alpha.png"} <= {p.name for p in (worst_dir / "figs").glob("*.png")}
    proc = command("plot", out, "-o", figs, "--metric", "nope")
    assert proc.returncode == 2 and "--metric nope" in proc.stderr
