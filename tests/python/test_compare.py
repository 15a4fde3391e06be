"""epac-compare (tools/epac_tools/compare.py): the table's shape, best PI as
the minimum of its sweep (recomputed here from the JSON, and one sweep
point re-run from its argv), a faulting run shown as a fault, the JSON,
the Monte Carlo line's figures from the per-draw RMS, Markdown, bad input,
and the growth test that keeps unstable runs out of best PI.  Short runs
(1.5-2 s) on two cheap rows with a three-point sweep; nothing depends on
how fast the machine is."""
import contextlib
import io
import json
import math
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

from epac_tools import compare
from epac_tools.mc import nearest_rank
from epac_tools.model import firmware_defaults

ROOT = Path(__file__).resolve().parents[2]
SIL = ROOT / "build" / "bin" / "epac-sil"
MC_BIN = ROOT / "build" / "bin" / "epac-mc"
KI = [0.0, 1e4, 3.2e5]
# every mode hits the plant's end stops at once: a fault in every column
TRIP = ["--row", "trip", "--scenario sine --set plant.travel=0.01"]


@pytest.fixture(scope="module", autouse=True)
def binaries():
    for b in (SIL, MC_BIN):
        if not b.exists():
            pytest.fail(f"{b} is missing: run `make` first (make test does)")


def run_compare(args):
    """compare.run(args) -> (exit status, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = compare.run(args)
    return code, out.getvalue(), err.getvalue()


def strict_json(path):
    return json.loads(path.read_text(), parse_constant=lambda c: pytest.fail(f"JSON has {c}"))


@pytest.fixture(scope="module")
def two_rows(tmp_path_factory):
    path = tmp_path_factory.mktemp("compare") / "c.json"
    code, out, err = run_compare(["--rows", "sine-enc,act-lag", "--ki", "0,1e4,3.2e5",
                                  "--duration", "2", "--mc", "0", "--jobs", "2",
                                  "--json", str(path), *TRIP])
    assert code == 0, err
    return out, strict_json(path)


def table(out):
    """The table's lines split into cells (cells never hold two spaces)."""
    lines = out.splitlines()
    i = next(n for n, l in enumerate(lines) if l.startswith("row "))
    body = []
    for l in lines[i + 2:]:
        if not l.strip():
            break
        body.append(re.split(r"\s{2,}", l.strip()))
    return re.split(r"\s{2,}", lines[i].strip()), body


def test_table_shape_and_header(two_rows):
    out, doc = two_rows
    head, body = table(out)
    assert head == list(compare.COLUMNS)
    assert [r[0] for r in body] == ["sine-enc", "act-lag", "trip"]
    assert all(len(r) == len(compare.COLUMNS) for r in body)
    # the header states the setup and the command
    assert "epac-sil --paper --rate 1000 --duration 2 --bus none --seed 1 --set k=100" in out
    assert "command: epac-compare --rows sine-enc,act-lag" in out
    assert "ki = 9794 1/s^2" in out or f"ki = {firmware_defaults()['ki']:g}" in out
    # the rows' definitions follow the table
    assert "sine-enc: sine, encoder" in out and "--set sensor.noise=1e-3" in out
    # numbers in the mode columns are the runs' own
    for r, row in zip(body[:2], doc["rows"][:2]):
        for col, mode in zip(r[1:5], compare.MODES):
            assert col == f"{row['modes'][mode]['rms_m_per_s']:.2e}"


def test_best_pi_is_the_minimum_of_its_sweep(two_rows):
    out, doc = two_rows
    _, body = table(out)
    for r, row in zip(body, doc["rows"]):
        sweep = row["sweep"]
        assert [p["ki"] for p in sweep] == KI and all(p["k"] == 100 for p in sweep)
        ok = [p for p in sweep
              if p["status"] == "ok" and not p["growing"] and p["rms_m_per_s"] is not None]
        assert row["excluded"] == len(sweep) - len(ok)
        assert r[7] == f"{row['excluded']}/{len(KI)}"
        if not ok:
            assert row["best_pi"] is None and r[5] == "none ok"
            continue
        best = min(ok, key=lambda p: p["rms_m_per_s"])
        assert row["best_pi"] == {"k": 100, "ki": best["ki"], "rms_m_per_s": best["rms_m_per_s"]}
        assert r[5] == f"{best['rms_m_per_s']:.2e}"
        assert r[6].rstrip("^") == compare.fmt_ki(best["ki"])
        ratio = row["modes"]["robust"]["rms_m_per_s"] / best["rms_m_per_s"]
        assert row["ratio_robust_best_pi"] == pytest.approx(ratio, rel=1e-12)
        assert r[10] == f"{ratio:.3g}"
        # best robust: the robust mode over the same ki grid, chosen the same way
        rsweep = row["robust_sweep"]
        assert [p["ki"] for p in rsweep] == KI
        rok = [p for p in rsweep
               if p["status"] == "ok" and not p["growing"] and p["rms_m_per_s"] is not None]
        rbest = min(rok, key=lambda p: p["rms_m_per_s"])
        assert row["best_robust"] == {"k": 100, "ki": rbest["ki"],
                                      "rms_m_per_s": rbest["rms_m_per_s"]}
        assert r[8] == f"{rbest['rms_m_per_s']:.2e}"
        assert r[9].rstrip("^") == compare.fmt_ki(rbest["ki"])
        assert r[11] == f"{rbest['rms_m_per_s'] / best['rms_m_per_s']:.3g}"
        values = {m: row["modes"][m]["rms_m_per_s"] for m in compare.MODES}
        values["best PI"] = best["rms_m_per_s"]
        values["best robust"] = rbest["rms_m_per_s"]
        assert row["winner"] == r[12] == min(values, key=values.get)
    # the sine-enc row: the run with ki 3.2e5 on the encoder is unstable
    # (faults) at the time of writing; whatever it does, a fault is excluded
    for p in doc["rows"][0]["sweep"]:
        if p["status"] != "ok":
            assert p["reason"] and p["exit_status"] == 3


def test_a_sweep_point_reruns_from_its_argv(two_rows, tmp_path):
    _, doc = two_rows
    p = doc["rows"][0]["sweep"][1]
    assert p["argv"][0] == "epac-sil" and "--out" not in p["argv"]
    proc = subprocess.run([str(SIL), *p["argv"][1:], "--out", str(tmp_path)],
                          capture_output=True, text=True)
    assert proc.returncode == p["exit_status"] == 0, proc.stderr
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["metrics"]["rms_err_m_per_s"] == p["rms_m_per_s"]
    assert s["params"]["ki"] == p["ki_run"] == 1e4 and s["mode"] == "pi"


def test_a_faulting_run_is_shown_as_a_fault(two_rows):
    out, doc = two_rows
    _, body = table(out)
    trip = body[2]
    assert all(c.startswith("fault") for c in trip[1:5]), trip
    assert trip[5:] == ["none ok", "-", f"{len(KI)}/{len(KI)}", "none ok", "-", "-", "-", "-"]
    row = doc["rows"][2]
    for m in compare.MODES:
        r = row["modes"][m]
        assert r["status"] == "fault" and r["exit_status"] == 3
        assert "end stop hit" in r["reason"]
        assert trip[1 + compare.MODES.index(m)] == f"fault@{r['fault_t_s']:.3g}s"
        assert f"trip / {m}: fault: end stop hit" in out
    assert row["best_pi"] is None and row["winner"] == "-"


def test_json_content(two_rows):
    _, doc = two_rows
    assert doc["tool"] == "epac-compare"
    assert doc["setup"]["ki_grid"] == KI and doc["setup"]["k_grid"] == [100.0]
    assert doc["setup"]["duration_s"] == 2 and doc["setup"]["rate_hz"] == 1000
    assert doc["runs"] == {"epac_sil": 3 * (4 + 2 * len(KI)), "epac_mc_draws": 0}
    assert "mc" not in doc
    ki_default = firmware_defaults()["ki"]
    for row in doc["rows"]:
        assert set(row["modes"]) == set(compare.MODES)
        for m, r in row["modes"].items():
            assert "--mode" in r["argv"] and r["argv"][r["argv"].index("--mode") + 1] == m
            assert r["argv"][1:3] == ["--paper", "--rate"]
            assert r["k_run"] == 100
        assert row["modes"]["pi"]["ki_run"] == pytest.approx(ki_default, rel=1e-6)
        assert row["options"][:2] == ["--scenario", "sine"]
    enc = doc["rows"][0]
    assert enc["options"] == ["--scenario", "sine", "--set", "sensor.noise=1e-3",
                              "--set", "sensor.res=1e-6"]
    ok = enc["modes"]["robust"]
    assert ok["status"] == "ok" and ok["rms_m_per_s"] > 0 and ok["max_m_per_s"] >= ok["rms_m_per_s"]
    # a 1 s window is too short to judge growth: not judged, never excluded
    assert ok["growth"] is None and ok["growing"] is False


def test_monte_carlo_line(tmp_path):
    path = tmp_path / "mc.json"
    code, out, err = run_compare(["--rows", "mc", "--mc", "6", "--ki", "0,1e4",
                                  "--duration", "2", "--json", str(path)])
    assert code == 0, err
    doc = strict_json(path)
    mc = doc["mc"]
    assert doc["rows"] == [] and mc["draws"] == 6
    assert doc["runs"]["epac_mc_draws"] == 6 * (4 + 2 * 2)
    for st in [*mc["modes"].values(), *mc["sweep"]]:
        x = np.sort([math.inf if v is None else v for v in st["rms_m_per_s"]])
        assert len(x) == st["draws"] == 6
        assert st["median_m_per_s"] == nearest_rank(x, 50.0)
        assert st["p95_m_per_s"] == nearest_rank(x, 95.0)
    # the default-ki pi column and the sweep run the same plants: ki = 0 is not
    # the default's figures
    assert mc["sweep"][0]["rms_m_per_s"] != mc["modes"]["pi"]["rms_m_per_s"]
    _, body = table(out)
    assert [r[0] for r in body] == ["mc median", "mc p95"]
    for r, which in zip(body, ("median", "p95")):
        key = f"{which}_m_per_s"
        ok = [p for p in mc["sweep"] if p["faulted"] == 0]
        best = min(ok, key=lambda p: p[key])
        assert mc[which]["best_pi"]["ki"] == best["ki"]
        assert r[5] == f"{best[key]:.2e}"
        assert r[1:5] == [f"{mc['modes'][m][key]:.2e}" for m in compare.MODES]
    assert "epac-mc --scenario sine --spread 0.3 --res 1e-6 --noise 1e-3" in out


def test_markdown(tmp_path):
    code, out, err = run_compare(["--rows", "sine", "--ki", "0", "--duration", "1.5",
                                  "--mc", "0", "--markdown"])
    assert code == 0, err
    lines = out.splitlines()
    i = lines.index("| " + " | ".join(compare.COLUMNS) + " |")
    assert lines[i + 1].startswith("|---|---:|")
    assert lines[i + 2].startswith("| sine | ") and lines[i + 2].count("|") == len(compare.COLUMNS) + 1
    assert lines[i + 3] == ""
    assert lines[0].startswith("epac-compare: ") and lines[0].endswith("  ")


@pytest.mark.parametrize("args, needle", [
    (["--rows", "nope"], "--rows: unknown nope"),
    (["--ki", "-1"], "--ki"),
    (["--ki", "a,b"], "--ki"),
    (["--jobs", "0"], "--jobs"),
    (["--mc", "-3"], "--mc"),
    (["--row", "sine", "--scenario sine"], "not a new row name"),
    (["--row", "x", "--mode pi"], "only --scenario S, --set N=V and --substeps N"),
    (["--row", "x", "--substeps 0"], "only --scenario S, --set N=V and --substeps N"),
    (["--row", "x", "--substeps many"], "only --scenario S, --set N=V and --substeps N"),
    (["--rows", "x", "--row", "x", "--set nope=1", "--mc", "0"], "epac-sil refused it"),
    (["--epac-sil", "/nonexistent/epac-sil", "--rows", "sine"], "missing"),
])
def test_bad_input_exit_2(args, needle):
    code, _, err = run_compare(args)
    assert code == 2 and needle in err, err


def test_a_row_gives_the_plant_its_substeps():
    """--substeps N in a --row reaches every run of the row (the SIL's plant
    needs more than --paper's 10 for stiff bristles)."""
    from epac_tools import compare
    args = compare.build_parser().parse_args(
        ["--rows", "stiff", "--row", "stiff", "--scenario sine:0.5:3 --substeps 64 --set k=50"])
    rows, mc = compare.select_rows(args)
    row = next(r for r in rows if r.name == "stiff")
    assert row.options() == ["--scenario", "sine:0.5:3", "--set", "k=50", "--substeps", "64"]
    assert not mc


def write_trace(path, t, vd, v):
    rows = ["t,vd,vd_dot,v,u,z,zhat,vhat,alpha,ahat,x_m"]
    rows += [f"{a:.6f},{b:.9g},0,{c:.9g},0,0,0,0,0,0,0" for a, b, c in zip(t, vd, v)]
    path.write_text("\n".join(rows) + "\n")


def test_growth_marks_an_unstable_run(tmp_path):
    t = np.arange(0, 4, 1e-3)
    vd = 10 * np.sin(10 * t)
    steady = tmp_path / "steady.csv"
    write_trace(steady, t, vd, vd + 1e-3 * np.sin(50 * t))
    assert compare.error_growth(steady, 1.0, 0.2) == pytest.approx(1.0, abs=0.05)
    growing = tmp_path / "growing.csv"
    write_trace(growing, t, vd, vd + 1e-6 * np.exp(2 * t) * np.sin(300 * t))
    g = compare.error_growth(growing, 1.0, 0.2)
    assert g > compare.GROWTH_LIMIT
    # too short a window is not judged
    short = tmp_path / "short.csv"
    write_trace(short, t[:3000], vd[:3000], vd[:3000] + 1e-6 * np.exp(4 * t[:3000]))
    assert math.isnan(compare.error_growth(short, 1.0, 0.2))
    # the square's edges are left out as the SIL's metrics leave them out:
    # a large error right after each jump of v_d does not count
    n = np.arange(len(t))
    sq = np.where((n // 1000) % 2 == 0, 10.0, -10.0)
    err = np.where((n % 1000 < 200) & (n > 2500), 5.0, 1e-3)
    square = tmp_path / "square.csv"
    write_trace(square, t, sq, sq + err)
    assert compare.error_growth(square, 1.0, 0.2) == pytest.approx(1.0)
    # a growing sweep point is not admissible, so never best PI
    pts = [{"status": "ok", "growing": True, "rms_m_per_s": 1e-9, "ki": 1.0},
           {"status": "ok", "growing": False, "rms_m_per_s": 1e-3, "ki": 2.0},
           {"status": "fault", "rms_m_per_s": 1e-12, "ki": 3.0}]
    for p in pts:
        p["admissible"] = compare.admissible(p)
    assert [p["admissible"] for p in pts] == [False, True, False]
    assert compare.best_of(pts, "rms_m_per_s")["ki"] == 2.0
