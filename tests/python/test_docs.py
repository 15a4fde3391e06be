"""The documentation's examples and figures, run against the code: each
`.venv/bin/epac-gains` and `.venv/bin/epac-log` example of tools/README.md,
each `$ .venv/bin/epac-gains ...` output block of docs/tools.md verbatim,
the built-in campaigns' sizes, modes and refusals as docs/campaigns.md
states them, epac-sil --help against the parameter table, and the exit
status of a bad --bus as docs/sil.md documents it."""
import re
import shlex
import shutil
import subprocess
from pathlib import Path

import pytest

from epac_tools import campaign_spec, sil
from epac_tools.protocol import MODE_NAMES

ROOT = Path(__file__).resolve().parents[2]
BIN = ROOT / ".venv" / "bin"
SIL = ROOT / "build" / "bin" / "epac-sil"
README = (ROOT / "tools" / "README.md").read_text()
TOOLS_MD = (ROOT / "docs" / "tools.md").read_text()
CAMPAIGNS_MD = (ROOT / "docs" / "campaigns.md").read_text()
SIL_MD = (ROOT / "docs" / "sil.md").read_text()


def examples(text, tool):
    """(command line, expected exit status) of each indented example of tool;
    a trailing '# ... exit N' comment gives the status, else 0."""
    out = []
    for line in text.splitlines():
        m = re.match(rf"^    \.venv/bin/{tool}(\s.*)?$", line)
        if not m:
            continue
        cmd, _, comment = (m.group(1) or "").partition("#")
        code = re.search(r"exit (\d)", comment)
        out.append((cmd.strip(), int(code.group(1)) if code else 0))
    return out


@pytest.mark.parametrize("cmd, code", examples(README, "epac-gains"))
def test_the_readmes_epac_gains_examples_run(cmd, code, tmp_path):
    proc = subprocess.run(f"{shlex.quote(str(BIN / 'epac-gains'))} {cmd}", shell=True,
                          cwd=tmp_path, capture_output=True, text=True)
    assert proc.returncode == code, proc.stdout[-2000:] + proc.stderr


@pytest.fixture(scope="module")
def log_dir(tmp_path_factory):
    """A folder with run.log: a 20 s SIL run's bus.log."""
    d = tmp_path_factory.mktemp("logs")
    subprocess.run([str(SIL), "--paper", "--duration", "20", "--out", str(d / "run")],
                   check=True, capture_output=True)
    shutil.copy(d / "run" / "bus.log", d / "run.log")
    return d


@pytest.mark.parametrize("cmd, code", examples(README, "epac-log"))
def test_the_readmes_epac_log_examples_run(cmd, code, log_dir):
    cmd = cmd.replace("build/out/", f"{ROOT}/build/out/")
    if "build/out/" in cmd and not (ROOT / "build" / "out" / "sine-adaptive").is_dir():
        subprocess.run(["sil/run-paper.sh", str(SIL), "build/out"], cwd=ROOT, check=True,
                       capture_output=True)
    proc = subprocess.run([str(BIN / "epac-log"), *shlex.split(cmd)], cwd=log_dir,
                          capture_output=True, text=True)
    assert proc.returncode == code, proc.stdout[-2000:] + proc.stderr


def output_blocks(text):
    """(command, printed text) of each ``` block that starts with '$ '."""
    for m in re.finditer(r"```\n\$ (\S+)([^\n]*)\n(.*?)```\n", text, re.S):
        yield m.group(1) + m.group(2), m.group(3)


@pytest.mark.parametrize("cmd, text", list(output_blocks(TOOLS_MD)))
def test_the_output_blocks_of_docs_tools_are_what_the_tools_print(cmd, text):
    argv = shlex.split(cmd)
    assert argv[0].startswith(".venv/bin/")
    proc = subprocess.run([str(ROOT / argv[0]), *argv[1:]], capture_output=True, text=True,
                          cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == text


def test_the_campaigns_are_as_documented():
    modes = {}
    for name in ("robustness", "gains", "rate"):
        c = campaign_spec.load(name)
        modes[name] = sorted({c.point(i)[0].get("mode") or "adaptive" for i in range(c.total)})
        assert f"{c.total} runs" in CAMPAIGNS_MD, name
        if "every mode" in c.description:
            assert modes[name] == sorted(MODE_NAMES.values()), name
    assert modes["robustness"] == ["adaptive", "none", "robust", "viscous"]
    assert "four modes, adaptive, viscous,\n  none and robust: 800 runs" in CAMPAIGNS_MD
    assert modes["rate"] == ["adaptive", "none", "viscous"]
    assert "three modes, adaptive, viscous and none: 30 runs" in CAMPAIGNS_MD
    # the gains campaign's refusals, by the drive's validation, as stated
    c = campaign_spec.load("gains")
    bad = {}
    for i in range(c.total):
        try:
            sil.check(**c.point(i)[0])
        except sil.SilConfigError as exc:
            name = str(exc).split("'")[1]
            bad[name] = bad.get(name, 0) + 1
    assert bad == {"dt": 60, "gamma": 135}
    assert "195 of the 420 combinations are refused" in CAMPAIGNS_MD
    assert "60 naming `'dt'`" in CAMPAIGNS_MD and "135\n  `'gamma'`" in CAMPAIGNS_MD
    assert "600 runs" not in CAMPAIGNS_MD


def test_sil_help_lists_every_parameter_with_the_tables_unit():
    text = subprocess.run([str(SIL), "--help"], capture_output=True, text=True,
                          check=True).stdout
    params = text.split("parameters (--set NAME=VALUE)")[1]
    assert "lists every name with its unit and the table's one line" in SIL_MD
    for name in ("m", "gamma", "ki", "v_max", "watchdog_ms", "enc_res", "alpha_hat0"):
        info = sil.param_info(name)
        assert re.search(rf"^  {re.escape(name)}\s+\[{re.escape(info['unit'])}\] ", params,
                         re.M), name


@pytest.mark.parametrize("spec", ["foo", "socketcand:99999", "socketcand:0,beacon=maybe",
                                  "socketcan:"])
def test_a_bad_bus_is_a_bad_option(spec, tmp_path):
    proc = subprocess.run([str(SIL), "--paper", "--duration", "0.01", "--bus", spec,
                           "--out", str(tmp_path / "o")], capture_output=True, text=True)
    assert proc.returncode == 2, proc.stderr
    assert f"--bus: '{spec}' is not inproc, none" in proc.stderr
    assert "a `--bus` that is not one of the forms below" in SIL_MD
