"""epac-ident run against a live SIL over socketcand: the plan runs (the
holds and ramps in the PI mode, the pre-sliding ramps in the force mode),
the log has both directions, the fit finds the plant (sigma0 by output
error), and the parameters the run changed are written back; a lost heartbeat and Ctrl-C bring the axis to a
stop and leave the log, run.json and what could be fitted."""

from __future__ import annotations

import json
import signal
import subprocess
import threading
import time
import uuid
from pathlib import Path

import numpy as np
import pytest

from live_sil import IDENT, PLANT, WAIT_S, live_sil
from waiting import wait_until

NODE = 2


@pytest.fixture
def live(tmp_path):
    yield from live_sil(tmp_path, NODE, PLANT)


def ident_args(port: int, out: Path, *extra: str) -> list[str]:
    """A shorter plan than the default (about 25 s of axis time): holds
    from 6 mm/s, where this plant's loop slides steadily, to 0.4 m/s."""
    return [str(IDENT), "run", "-i", "socketcand", "-c", "can0", "--bus-kwargs",
            "host=127.0.0.1", f"port={port}", "--node", str(NODE), "--travel=-0.2:0.2",
            "--force-max", "500", "--v-max", "0.5", "--speeds", "8", "--v-min", "6e-3",
            "--settle", "5e-3",
            "--timeout", "5", "-q", "-o", str(out), *extra]


def start_streaming(port: int, out: Path) -> tuple[subprocess.Popen, Path]:
    """epac-ident run in the background, once its log has grown past the
    set-up (the holds stream): the process and the log's path."""
    run = subprocess.Popen(ident_args(port, out), stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)
    log = out / "ident.log"
    assert wait_until(lambda: log.exists() and log.stat().st_size > 400_000, WAIT_S)
    return run, log


def test_run_identifies_the_live_axis_and_restores_the_drive(live, tmp_path):
    proc, port = live
    out = tmp_path / "id"
    r = subprocess.run(ident_args(port, out), capture_output=True, text=True, timeout=600)
    assert r.returncode in (0, 1), r.stdout + r.stderr      # 1: model class not ok
    info = json.loads((out / "run.json").read_text())
    assert info["stop_reason"] == "plan done", info
    # every parameter it changed is back, and it said so
    assert set(info["restored"]) == {"mode", "force_max", "v_max", "a_max", "pos_min",
                                     "pos_max", "telemetry_hz", "m", "l1", "l2", "ko", "gamma"}
    # the mass probe gave the PI loop the axis's mass (from 0.5 kg)
    assert info["probe"][0]["model_m"] == 0.5
    assert info["model_m"] == pytest.approx(PLANT["m"], rel=0.1)
    assert "restore_failed" not in info
    # the pre-sliding segments are skipped, and the run says why
    # every segment ran, the force ramps and the reversal in the force mode
    # (below f_m: no break-away on this plant)
    assert all(s["status"].startswith("done") for s in info["segments"]), info["segments"]
    assert {s["kind"] for s in info["segments"]} >= {"probe", "hold", "accel", "presliding",
                                                     "reversal", "breakaway"}
    # each break-away ramp ended where the axis slid, at a force near
    # k_ba f_M (the elastic range's end, eq. (7)), and the run brought it
    # back in the PI mode for the next
    slid = [s for s in info["segments"] if s["kind"] == "breakaway"]
    assert len(slid) == 4 and all("slid at" in s["status"] for s in slid), slid
    # then a creep ramp each way, from the 4 s ramp's onset that way
    creep = [s for s in info["segments"] if s["kind"] == "creep"]
    assert len(creep) == 2 and all(s["status"].startswith("done") for s in creep), creep
    assert info["fc_for_force_n"] == pytest.approx(PLANT["fc"], rel=0.02)
    # every force segment started from rest (0 N, the axis still), and the
    # axis time the run took, on the drive's clock, is the plan's give or
    # take its moves, rests and the ramps that ended at the onset
    force = [s for s in info["segments"] if s["kind"] in ("presliding", "reversal",
                                                          "breakaway", "creep")]
    assert force and all(s["rest"].startswith("at rest after") for s in force), force
    assert "not_at_rest" not in info
    assert 0.5 * info["plan_s"] < info["axis_s"] < 1.5 * info["plan_s"], info
    doc = json.loads((out / "ident.json").read_text())
    assert doc["params"]["fc"]["value"] == pytest.approx(PLANT["fc"], rel=0.02)
    lo, hi = doc["params"]["m"]["ci95"]
    assert lo < doc["params"]["m"]["value"] < hi
    assert doc["params"]["m"]["value"] == pytest.approx(PLANT["m"], rel=0.2)
    # sigma0 by output error over the pre-sliding segments of the log
    # 3 ramps and the reversal, the 4 s break-aways and the creep ramps (a
    # 0.4 s ramp's window before its onset may be too short to be one)
    assert 8 <= doc["presliding_segments"] <= 10
    # every break-away ramp an onset the fit matched within a few % of f_m
    fit = doc["breakaway_fit"]
    assert len(fit["ramps"]) == 6
    assert max(abs(r["residual_n"]) for r in fit["ramps"]) < 0.05 * PLANT["fc"], fit
    s0 = doc["params"]["sigma0"]
    assert s0["value"] == pytest.approx(PLANT["sigma0"], rel=0.05)
    assert s0["ci95"][0] < PLANT["sigma0"] < s0["ci95"][1]
    # the break-away ramps pass k_ba f_M (the plant's k_ba is the SIL's
    # default, 0.7169): k_ba within 0.1, inside its interval
    kba = doc["params"]["kba"]
    assert kba["value"] == pytest.approx(0.7169, abs=0.1), kba
    assert kba["ci95"][0] <= kba["value"] <= kba["ci95"][1]
    assert (out / "presliding.png").exists() and (out / "oe.png").exists()
    assert doc["run"]["stop_reason"] == "plan done"
    # the log holds both directions: the master's SetVelocity (id NODE<<5|1)
    # and the drive's telemetry
    text = (out / "ident.log").read_text()
    assert f" {(NODE << 5) | 1:03X}#" in text and f" {(NODE << 5) | 8:03X}#" in text
    # the drive: still alive and disabled (its heartbeat, id NODE<<5|2,
    # keeps coming) and no end stop was hit
    assert proc.poll() is None


def test_a_lost_heartbeat_stops_the_run_and_leaves_what_it_has(live, tmp_path):
    """The SIL stops (SIGSTOP) for 1 s during the holds: the run stops on the
    lost heartbeat, the drive's watchdog stops the axis, and the log and
    run.json are there, with the reason."""
    proc, port = live
    out = tmp_path / "id"
    run, log = start_streaming(port, out)
    proc.send_signal(signal.SIGSTOP)
    time.sleep(1.0)                        # the stall itself (what is tested)
    proc.send_signal(signal.SIGCONT)
    stdout, stderr = run.communicate(timeout=WAIT_S * 3)
    assert (out / "run.json").exists(), stdout + stderr
    info = json.loads((out / "run.json").read_text())
    assert "no heartbeat" in info["stop_reason"] or "Fault" in info["stop_reason"], info
    assert run.returncode not in (0, 1), stdout + stderr
    assert log.stat().st_size > 400_000
    assert "fit" in info                    # fitted, or why not


def test_ctrl_c_stops_the_axis_and_restores_the_drive(live, tmp_path):
    proc, port = live
    out = tmp_path / "id"
    run, log = start_streaming(port, out)
    run.send_signal(signal.SIGINT)
    stdout, stderr = run.communicate(timeout=WAIT_S * 3)
    assert run.returncode == 130, stdout + stderr
    info = json.loads((out / "run.json").read_text())
    assert info["stop_reason"] == "interrupted"
    assert "stop_error" not in info, info          # the Disable was confirmed
    assert set(info["restored"]) >= {"mode", "pos_min", "pos_max"}
    assert proc.poll() is None


def test_a_lost_bus_stops_the_run_and_leaves_a_readable_log(live, tmp_path):
    """The SIL dies (SIGKILL: the socketcand connection drops) during the
    holds: the run stops with the reason, writes run.json, and the log it
    wrote up to then reads back (the fit says what it lacks)."""
    proc, port = live
    out = tmp_path / "id"
    run, log = start_streaming(port, out)
    proc.kill()
    proc.wait()
    stdout, stderr = run.communicate(timeout=WAIT_S * 3)
    assert (out / "run.json").exists(), (run.returncode, stdout, stderr)
    info = json.loads((out / "run.json").read_text())
    assert run.returncode not in (0, 1), (stdout, stderr, info)
    assert info["stop_reason"] != "plan done", info
    assert "fit" in info
    from epac_tools.logio import read_batches
    frames = sum(len(b) for b in read_batches(log))
    assert frames > 1000


def refused_before_writing(drive, tmp_path, capsys, timeout_s):
    """Run `epac-ident run` against `drive` (a FakeDrive the run must refuse)
    and check that it asked the drive's version and then wrote nothing to it:
    no parameter, command or set-point, never enabled. Returns the exit code,
    stderr and run.json for the caller's own checks of the reason."""
    from test_master import PROTO
    from epac_tools import ident
    drive.start()
    try:
        code = ident.run(["run", "-i", "virtual", "-c", drive.channel,
                          "--node", str(NODE),
                          "--travel=-0.2:0.2", "--force-max", "500", "--v-max", "0.5",
                          "--timeout", str(timeout_s), "-q",
                          "-o", str(tmp_path / "id")])
    finally:
        drive.stop()
    err = capsys.readouterr().err
    asked = [PROTO.decode(m).name for m in drive.received if PROTO.decode(m) is not None]
    assert "VersionQuery" in asked
    assert not {"ParamWrite", "Command", "SetVelocity", "SetForce"} & set(asked), asked
    assert drive.state == 0                  # never enabled
    info = json.loads((tmp_path / "id" / "run.json").read_text())
    return code, err, info


@pytest.mark.parametrize("protocol", [6, 1])
def test_a_drive_of_an_older_protocol_is_refused_before_anything_is_written(
        tmp_path, capsys, protocol):
    """A drive whose SetForce has no ForceRate (protocol 6 and before) would
    refuse the run's 8-byte SetForce by its length: the run says so from the
    drive's Version and stops before it writes a parameter or enables."""
    from test_master import FakeDrive
    from epac_tools.errors import EXIT_DRIVE
    drive = FakeDrive("epac_" + uuid.uuid4().hex[:8], node=NODE, protocol=protocol)
    code, err, info = refused_before_writing(drive, tmp_path, capsys, timeout_s=2)
    assert code == EXIT_DRIVE, err
    assert f"protocol {protocol}; epac-ident run needs protocol 7 or later" in err
    assert "protocol" in info["stop_reason"], info


def test_a_drive_that_never_answers_version_is_refused_before_anything_is_written(
        tmp_path, capsys):
    """A node that sends heartbeats but never answers VersionQuery (not an
    epac drive, or firmware before Version): the run says so, exits as for
    a silent node and writes nothing to the drive."""
    from test_master import PROTO, FakeDrive
    from epac_tools.errors import EXIT_SILENT

    class NoVersion(FakeDrive):
        def _handle(self, msg, now):
            dec = PROTO.decode(msg)
            if dec is not None and dec.name == "VersionQuery":
                return
            super()._handle(msg, now)

    drive = NoVersion("epac_" + uuid.uuid4().hex[:8], node=NODE, protocol=7)
    code, err, info = refused_before_writing(drive, tmp_path, capsys, timeout_s=1)
    assert code == EXIT_SILENT, err
    assert f"node {NODE} did not answer VersionQuery" in err, err
    assert "VersionQuery" in info["stop_reason"], info


@pytest.mark.parametrize("extra,flag", [
    ({"delta": 1.5, "vs": 1e-2}, "Stribeck exponent"),
    ({"ripple": 5.0, "ripple_period": 0.01}, "force ripple"),
    ({"load": 20.0}, "constant load"),
])
def test_a_plant_outside_the_model_class_is_flagged(tmp_path, extra, flag):
    """The live test's plant with a Stribeck exponent of 1.5 (and v_s 10
    mm/s: the exponent shows where the holds sample the dip), a position
    ripple of 5 N every 10 mm, or a constant load of 20 N, at ten times real
    time with the default plan: ident.json says model_class_ok false with a
    note naming it, and so does stdout (exit 1)."""
    gen = live_sil(tmp_path, NODE, dict(PLANT, **extra), extra=("--rtf", "10",
                                                                "--keep-step"))
    proc, port = next(gen)
    try:
        out = tmp_path / "id"
        # the whole default plan (holds from 1 mm/s: the dip's shape shows)
        args = [a for a in ident_args(port, out)]
        for opt in ("--speeds", "--v-min", "--settle"):
            i = args.index(opt)
            del args[i:i + 2]
        r = subprocess.run(args, capture_output=True, text=True, timeout=600)
        assert r.returncode == 1, r.stdout + r.stderr
        doc = json.loads((out / "ident.json").read_text())
        assert doc["model_class_ok"] is False
        assert any(flag in n for n in doc["model_class_notes"]), doc["model_class_notes"]
        assert "model class NOT ok" in r.stdout and flag in r.stdout
    finally:
        gen.close()


def test_the_run_accelerates_by_the_force_the_friction_leaves():
    """After the probe: half the force left over twice the friction, over
    the mass, at most a_max; the least acceleration, not a_max, when the
    friction leaves no force over (a heavy axis with a small force limit)."""
    from epac_tools import ident, ident_run
    lim = ident.PlanLimits(-0.25, 0.25, 100.0, 1.0, a_max_m_per_s2=10.0)
    assert ident_run.run_acceleration(lim, 1.0, 10.0) == 10.0          # 40 m/s^2 possible
    assert ident_run.run_acceleration(lim, 20.0, 10.0) == pytest.approx(2.0)
    assert ident_run.run_acceleration(lim, 20.0, 60.0) == ident_run.A_RUN_MIN
    assert ident_run.run_acceleration(lim, 1e6, 1.0) == ident_run.A_RUN_MIN


def drive_force(frames, arrive_tick, n_ticks, tick):
    """The force of each tick as the drive takes SetForce frames arriving
    at the given ticks (the force mode's law, epac_app.h: toward Force by at
    most ForceRate a tick, 0 at once); frames of one tick: the last wins."""
    f, k, out = 0.0, 0, []
    for i in range(n_ticks):
        while k < len(frames) and arrive_tick[k] <= i:
            sig = frames[k][1]
            k += 1
        if k:
            target, rate = sig["Force"], sig["ForceRate"]
            step = rate * tick
            f = target if rate == 0.0 else min(max(target, f - step), f + step)
        out.append(f)
    return np.array(out)


@pytest.mark.parametrize("kind,value,duration", [("breakaway", 5.0, 4.0),
                                                 ("presliding", -0.95, 3.0),
                                                 ("creep", 0.9, 12.5),
                                                 ("reversal", 0.8, 3.0)])
def test_force_frames_are_the_profile_whatever_the_frames_timing(kind, value, duration):
    """force_frames cuts a segment's profile into straight pieces, each frame
    asking for its piece's end at its rate, the last at once: frames on time
    give the profile at every frame's slot; frames late by up to two slots,
    skipped, or two in one tick (a loaded master) leave a ramp's forces as
    they were once the ramp began, and every force stays inside the
    profile's range (no overshoot past a piece's end)."""
    from epac_tools import ident, ident_run
    rate_hz, per = 100.0, 10                       # frames at 100 Hz, ticks at 1 kHz
    tick = 1.0 / (rate_hz * per)
    seg = ident.Segment(kind, "force", value, duration, 0.0, 0.0)
    f = ident.force_profile(seg, 100.0, rate_hz, 2000.0, onset_n=300.0)
    frames = ident_run.force_frames(f, rate_hz)
    assert len(frames) == f.size and frames[-1][1]["ForceRate"] == 0.0
    if kind != "reversal":
        pieces = {(s["Force"], s["ForceRate"]) for _, s in frames}
        assert len(pieces) <= 5, pieces           # a few pieces, not a stream
    n = f.size * per
    on_time = drive_force(frames, [k * per for k in range(len(frames))], n, tick)
    # each frame's ramp lands on the profile's next value by the next slot
    scale = max(1.0, float(np.max(np.abs(f))))
    assert np.allclose(on_time[per - 1::per][:-1], f[1:], rtol=0.0, atol=1e-9 * scale)
    rng = np.random.default_rng(3)
    late = np.array([k * per + int(rng.integers(0, 2 * per)) for k in range(len(frames))])
    late[1:] = np.maximum.accumulate(late[1:])
    late[0] = 0                                    # the first on time
    keep = rng.random(len(frames)) > 0.3          # 30 % skipped
    keep[0] = keep[-1] = True
    idx = np.flatnonzero(keep)
    jittered = drive_force([frames[i] for i in idx], late[idx], n + 3 * per, tick)[:n]
    lo, hi = min(0.0, float(np.min(f))), max(0.0, float(np.max(f)))
    assert np.all(jittered >= lo - 1e-9) and np.all(jittered <= hi + 1e-9)
    if kind in ("breakaway", "presliding"):
        # the first piece, a ramp asked for in its first frame: the same
        # at every tick until the next piece's first frame is due
        first_change = next(i for i, (_, s) in enumerate(frames)
                            if (s["Force"], s["ForceRate"]) != (frames[0][1]["Force"],
                                                                frames[0][1]["ForceRate"]))
        span = first_change * per
        assert np.array_equal(jittered[:span], on_time[:span])


class _StalledReader:
    """A _Watch whose reader thread has stopped after the first sample: the
    drive's clock it shows stays at 0 s; after give_up_s of wall time it
    reports a lost heartbeat (what ends a stream that waits for samples)."""

    def __init__(self, give_up_s: float):
        self.t_end = time.perf_counter() + give_up_s

    def drive_now(self) -> float:
        return 0.0

    def trouble(self, _proto, _hb_s) -> str | None:
        return "no heartbeat: lost" if time.perf_counter() > self.t_end else None


class _SendLog:
    proto = None

    def __init__(self):
        self.sent: list[tuple[str, dict]] = []

    def send(self, name: str, _node: int, signals: dict) -> None:
        self.sent.append((name, dict(signals)))

    def check_bus(self) -> None:
        pass


def paced_args():
    from types import SimpleNamespace
    # 100 frames a second on a drive clock that runs with the wall clock
    return SimpleNamespace(rate=100.0, heartbeat_ms=100.0, clock_rate=1.0, quiet=True,
                           node=NODE)


def test_a_reader_that_lags_never_holds_the_axis_at_speed():
    """A hold at 0.1 m/s, then its ramp down to rest, paced while the
    reader of the drive's samples has stalled (their clock stays at 0 s):
    the hold's frames past DRIVE_AHEAD_MAX_S wait for samples that do not
    come, but the ramp down goes on the wall clock's schedule and reaches
    0 m/s, and the waiting hold frames give way to it (not sent late,
    which would hold the axis at speed for as long as the reader lags)."""
    from epac_tools import ident_run
    hold = [("SetVelocity", {"Vd": 0.1, "VdDot": 0.0})] * 20
    down = [("SetVelocity", {"Vd": 0.1 * (1 - i / 20), "VdDot": -0.5}) for i in range(1, 21)]
    link, info, entry = _SendLog(), {}, {}
    why = ident_run._paced(paced_args(), link, _StalledReader(3.0), hold + down, info,
                           entry, "hold")
    assert why is None, entry
    vd = [s["Vd"] for _, s in link.sent]
    held = int(ident_run.DRIVE_AHEAD_MAX_S * 100.0) + 1
    assert vd.count(0.1) <= held                   # the rest of the hold gave way
    assert vd[-1] == 0.0                           # the ramp reached rest
    assert all(b <= a for a, b in zip(vd, vd[1:]))
    assert info["skipped_slots"] >= 20 - held
    assert info["ahead_of_samples"] >= 1


def test_frames_that_speed_the_axis_up_still_wait_for_the_drives_samples():
    """A ramp up paced while the samples stall: no more than
    DRIVE_AHEAD_MAX_S of it goes ahead of them, and the stream ends on the
    lost heartbeat, not by running the ramp blind."""
    from epac_tools import ident_run
    up = [("SetVelocity", {"Vd": 0.005 * i, "VdDot": 0.5}) for i in range(40)]
    link, info, entry = _SendLog(), {}, {}
    why = ident_run._paced(paced_args(), link, _StalledReader(0.5), up, info, entry, "up")
    assert why is not None and "lost" in why
    assert len(link.sent) <= int(ident_run.DRIVE_AHEAD_MAX_S * 100.0) + 1
    assert "ahead_of_samples" not in info


class _VirtualTime:
    """time for ident_run._paced: a clock that moves only when it sleeps
    (the test's timing is the code's, whatever the host's load)."""

    def __init__(self):
        self.t = 0.0

    def perf_counter(self) -> float:
        return self.t

    monotonic = perf_counter

    def sleep(self, s: float) -> None:
        self.t += max(s, 1e-4)


class _FastAxis(_SendLog):
    """A drive on the virtual clock whose own clock runs ``rate`` times it
    and whose axis moves ``gain`` times as far as the SetVelocity frames
    ask: the link the frames go to and the _Watch that reads it, its
    samples on time.  ``sent_at``: the drive's clock at each frame."""

    def __init__(self, vt: _VirtualTime, rate: float, gain: float):
        super().__init__()
        self.vt, self.rate, self.gain = vt, rate, gain
        self.lock = threading.Lock()
        self.sent_at: list[float] = []
        self.x, self.vd, self.t_x = 0.0, 0.0, 0.0

    def drive_now(self) -> float:
        return self.vt.t * self.rate

    def trouble(self, _proto, _hb_s) -> str | None:
        return None

    def _advance(self) -> None:
        now = self.drive_now()
        self.x += self.gain * self.vd * (now - self.t_x)
        self.t_x = now

    def position_now(self) -> tuple[float, bool]:
        self._advance()
        return (self.x, True)

    def send(self, name: str, node: int, signals: dict) -> None:
        self._advance()
        super().send(name, node, signals)
        self.sent_at.append(self.drive_now())
        self.vd = float(signals["Vd"])


def test_a_drive_faster_than_it_was_timed_gets_its_frames_on_its_own_clock(monkeypatch):
    """A live SIL timed at its --rtf while its host was loaded runs twice
    as fast once the load goes: the frames follow its samples, each sent
    by its time on the drive's clock, not on the wall clock at the old
    rate (which would send the ramp down of a hold ever later: a hold
    longer than planned, into the travel's end)."""
    from epac_tools import ident_run
    vt = _VirtualTime()
    monkeypatch.setattr(ident_run, "time", vt)
    drive = _FastAxis(vt, rate=2.0, gain=1.0)
    hold = [("SetVelocity", {"Vd": 0.1, "VdDot": 0.0})] * 20
    down = [("SetVelocity", {"Vd": 0.1 * (1 - i / 20), "VdDot": -0.5}) for i in range(1, 21)]
    info, entry = {}, {}
    why = ident_run._paced(paced_args(), drive, drive, hold + down, info, entry, "hold")
    assert why is None, entry
    assert len(drive.sent) + info.get("skipped_slots", 0) == 40
    assert drive.sent[-1][1]["Vd"] == 0.0
    period = 1.0 / paced_args().rate
    frames = hold + down
    k = 0
    for (_, sig), at in zip(drive.sent, drive.sent_at):
        while frames[k][1] != sig:
            k += 1                                 # a skipped slot
        assert at <= k * period + period, (k, at)  # never a period late
        k += 1


@pytest.mark.parametrize("gain", [2.0, 0.5])
def test_a_hold_ends_by_distance_on_an_axis_ahead_of_its_frames(monkeypatch, gain):
    """A hold of 1 s at 0.1 m/s, then its ramp down, with plan_x (as
    _stream gives it): on an axis that moves twice as far as its frames
    say, the ramp down starts once it has come the plan's 0.1 m (some 50
    frames of the hold, not 100) and runs whole to rest, counted in
    ended_by_position; on an axis that lags (half as far) the hold runs
    its whole time and nothing is cut."""
    from epac_tools import ident_run
    vt = _VirtualTime()
    monkeypatch.setattr(ident_run, "time", vt)
    drive = _FastAxis(vt, rate=1.0, gain=gain)
    rate = paced_args().rate
    hold = [("SetVelocity", {"Vd": 0.1, "VdDot": 0.0})] * 100
    down = [("SetVelocity", {"Vd": 0.1 * (1 - i / 20), "VdDot": -0.5}) for i in range(1, 21)]
    vd = np.array([s["Vd"] for _, s in hold + down])
    plan_x = np.concatenate(([0.0], np.cumsum(vd)[:-1])) / rate    # VdDot 0 in the hold
    info, entry = {}, {}
    why = ident_run._paced(paced_args(), drive, drive, hold + down, info, entry, "hold",
                           plan_x=plan_x)
    assert why is None, entry
    sent = [s["Vd"] for _, s in drive.sent]
    assert sent[-20:] == [s["Vd"] for _, s in down]            # the whole ramp down
    if gain > 1.0:
        assert 45 <= sent.count(0.1) <= 55, sent.count(0.1)
        assert info["ended_by_position"] == 1
        assert entry["cut_s"] == pytest.approx(0.01 * (100 - sent.count(0.1)), abs=0.02)
        # the plan's 0.1 m, then the ramp down at twice its 9.5 mm (the
        # hold's 100 frames would have taken it 0.22 m)
        assert drive.x < 0.1 + gain * 0.0095 + 0.005, drive.x
    else:
        assert sent.count(0.1) == 100
        assert "ended_by_position" not in info and "cut_s" not in entry


def test_the_drives_clock_counts_the_wait_of_samples_read_late():
    """_Watch on a loaded host: a sample read 50 ms after the bus stamped
    it (and after the others) moves the drive's clock on by those 50 ms at
    its rate, and its position by the velocity over them; a bus whose
    stamps run 0.3 s behind the host's clock throughout adds nothing."""
    from epac_tools import ident_run
    from epac_tools.protocol import Decoded
    w = ident_run._Watch(NODE)
    w.sample_period_s, w.clock_rate = 0.004, 10.0
    offset = 0.3                                   # the bus's own clock

    def sample(seq: int, late_s: float) -> None:
        t = time.time() - offset - late_s
        w(Decoded("TelemetryA", NODE, {"V": 0.2, "Vd": 0.2, "Seq": seq}, t))
        w(Decoded("TelemetryD", NODE, {"State": 1, "FlagTravelBrake": 0, "Position": 0.1,
                                       "FlagPositionValid": 1, "Seq": seq}, t))

    for seq in range(10):
        sample(seq, 0.0)
    now = w.drive_now()
    assert 9 * 0.004 <= now <= 9 * 0.004 + 2 * 0.004 + 1e-3      # the offset cancels
    assert w.position_now()[0] == pytest.approx(0.1, abs=1e-3)
    sample(10, 0.05)
    now = w.drive_now()
    assert now >= 10 * 0.004 + 0.05 * 10.0 - 0.01                 # 0.5 s of the drive's
    assert now <= 10 * 0.004 + 0.05 * 10.0 + 2 * 0.004 + 0.01
    assert w.position_now()[0] == pytest.approx(0.1 + 0.2 * 0.5, abs=0.005)
    assert w.position_now()[1] is True


def test_what_slows_the_axis():
    from epac_tools.ident_run import slows
    assert slows({"Vd": 0.1}, {"Vd": 0.05}) and slows({"Vd": -0.1}, {"Vd": 0.0})
    assert slows({"Vd": 0.1}, {"Vd": -0.1})        # the other way: through rest
    assert not slows({"Vd": 0.1}, {"Vd": 0.1}) and not slows({"Vd": 0.0}, {"Vd": -0.01})
    assert slows({"Force": 3.0, "ForceRate": 1.0}, {"Force": 1.0, "ForceRate": 1.0})
    assert not slows({"Force": 1.0, "ForceRate": 1.0}, {"Force": 3.0, "ForceRate": 1.0})
