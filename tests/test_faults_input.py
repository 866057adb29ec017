"""Faults of input, pre-flight, messages, progress and defaults (issue 20, items 3, 5, 6, 7): each case is
run as a user runs it (``dempoly ...`` in this process, its stdout and stderr read) and classified.

The outcomes: ``named error`` (exit 2, one ``dempoly…: error: …`` line that contains what the case
expects: the file's key, the flag), ``right result`` (exit 0 and what the case expects printed),
``raw traceback`` (an exception escaped) or ``silent acceptance`` (exit 0 where an error was due). The
table of outcomes is printed (``pytest -s``); the suite asserts 0 raw tracebacks and 0 silent
acceptances, and that every case got the outcome it expects. No case runs a simulation longer than a
few hundred steps of the numpy engine: the suite stays fast.
"""

from __future__ import annotations

import json
import math
import os
import socket
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

import dempoly
from dempoly.cli import main
from dempoly.errors import InvalidParameterError, InvalidPolygonError
from dempoly.progress import Heartbeat, Reporter

BASE = """version = 1
[scene]
thickness = 1.0
[contact]
gamma_n = 0.1
[run]
duration = 0.001
engine = "numpy"
[[walls]]
shape = "box"
center = [0.0, -1e-3]
size = [40e-3, 2e-3]
"""
LATTICE = """[[bodies]]
placement = "lattice"
sides = 12
radius = 0.5e-3
origin = [-2e-3, 1e-3]
rows = 3
columns = 3
"""
SINGLE = """[[bodies]]
sides = 6
radius = 0.5e-3
position = [{x}, {y}]
"""
RANDOM = """[[bodies]]
placement = "random"
sides = 12
radius = 0.5e-3
count = 5
region = [-10e-3, 0.0, 10e-3, 10e-3]
"""
POUR = """[[bodies]]
sides = 6
radius = 0.5e-3
position = [5e-3, 1e-3]
fixed = true
[[bodies]]
placement = "pour"
sides = 6
radius = 0.5e-3
count = 10
source = {source}
interval = 1e-3
"""
# Words of dempoly's Python API that a command-line user cannot act on (issue 20).
PYTHON_ADVICE = ("suggest_dt(scene)", "dempoly.suggest_dt", "max_overlap_fraction", "dt_check='")


@dataclass
class Case:
    name: str
    argv: list[str]
    expect: str  # "error" or "ok"
    says: tuple[str, ...] = ()  # what the message (stderr for an error, all output for ok) contains
    env: dict | None = None


def _file(tmp: Path, name: str, text: str) -> str:
    path = tmp / f"{name}.toml"
    path.write_text(text)
    return str(path)


def _cases(tmp: Path) -> list[Case]:
    f = lambda name, text: _file(tmp, name, BASE + text)  # noqa: E731
    check = lambda path, *more: ["run", path, "--check", *more]  # noqa: E731
    lattice = f("lattice", LATTICE)
    big = SINGLE.format(x=0.0, y=0.6).replace("0.5e-3", "0.5")
    small = SINGLE.format(x=3.0, y=0.01).replace("0.5e-3", "0.5e-6")
    latin = tmp / "latin.toml"
    latin.write_bytes(b'name = "caf\xe9"\n')
    closed = socket.socket()
    closed.bind(("127.0.0.1", 0))
    port = closed.getsockname()[1]
    closed.close()  # nothing listens on it now
    cases = [
        Case("a valid lattice", check(lattice), "ok", ("passed the pre-flight", "estimate:", "steps")),
        Case("lattice at 33 % overlap", check(lattice, "--set", "bodies.0.spacing=0.67e-3"), "error",
             ("bodies[0]", "overlap by", "spacing")),
        Case("two coincident bodies", check(f("twins", SINGLE.format(x=0, y=1e-3) * 2)), "error",
             ("bodies[0]", "coincide")),
        Case("a body inside a wall", check(f("walled", SINGLE.format(x=0, y=-1e-3))), "error",
             ("walls[0]", "out of the wall")),
        Case("a pour source inside a wall", check(f("pour", POUR.format(source="[0.0, -1e-3]"))), "error",
             ("bodies[1].source", "wall 0")),
        Case("an all-fixed scene", check(lattice, "--set", "bodies.0.fixed=true"), "error",
             ("nothing moves", "fixed = false")),
        Case("dt five times the stability limit", check(lattice, "--set", "run.dt=8e-5"), "error",
             ("run.dt", '"suggest"', "--set run.dt=")),
        Case("dt above the limit, with --yes", check(lattice, "--set", "run.dt=8e-5", "--yes"), "error",
             ("run.dt", "--yes does not run it", "--set run.dt_check=ignore", 'run.dt_check = "ignore"')),
        Case("dt above the limit, run.dt_check = ignore", check(lattice, "--set", "run.dt=8e-5", "--set",
                                                               "run.dt_check=ignore"), "ok",
             ("dempoly: warning:", "stability limit", 'run.dt_check = "ignore"', "passed the pre-flight")),
        Case("dt above the safe step, run.dt_check = raise", check(lattice, "--set", "run.dt=1.2e-5",
                                                                  "--set", "run.dt_check=raise"), "error",
             ("run.dt", 'run.dt_check = "raise"')),
        Case("run.dt_check misspelt", check(lattice, "--set", "run.dt_check=never"), "error",
             ("run.dt_check", "ignore")),
        Case("dt five times the suggested", check(lattice, "--set", "run.dt=1.2e-5"), "ok",
             ("dempoly: warning:", "run.dt", '"suggest"')),
        Case("dt = suggest at gamma_n = 3", check(lattice, "--set", "contact.gamma_n=3.0"), "ok",
             ("passed the pre-flight",)),
        Case("duration = 1e6", check(lattice, "--set", "run.duration=1e6"), "error",
             ("too long", "run.duration", "--yes")),
        Case("a 1 um body beside a 1 m one", check(f("tiny", big + small)), "error", ("too long", "--yes")),
        Case("a 1e5 x 1e5 lattice", check(lattice, "--set", "bodies.0.rows=100000", "--set",
                                          "bodies.0.columns=100000"), "error", ("cannot fit in memory",)),
        Case("a ring of 1e6 segments", check(f("ring", RANDOM + '[[walls]]\nshape = "ring"\nradius = 0.1\n'
                                               "segments = 1000000\n")), "error", ("walls[1].segments",)),
        Case("count = 1e12", check(f("count", RANDOM), "--set", "bodies.0.count=1000000000000"), "error",
             ("cannot fit in memory", "count")),
        Case("count = 1e12 as a float", check(f("countf", RANDOM), "--set", "bodies.0.count=1e12"), "error",
             ("bodies[0].count", "whole number")),
        Case("count = 99999999999999999999", check(f("count2", RANDOM), "--set",
                                                   "bodies.0.count=99999999999999999999"), "error",
             ("cannot fit in memory",)),
        Case("thickness = 1e-300", check(lattice, "--set", "scene.thickness=1e-300"), "error",
             ("scene.thickness",)),
        Case("sides = 1e9", check(lattice, "--set", "bodies.0.sides=1000000000"), "error",
             ("bodies[0].sides",)),
        Case("a body far from the origin", check(f("far", SINGLE.format(x=1e20, y=0))), "error",
             ("bodies[0].position", "towards the origin")),
        Case("a fixed body with a velocity", check(f("fixedv", SINGLE.format(x=0, y=1e-3)
                                                     + "fixed = true\nvelocity = [1.0, 0.0]\n")),
             "error", ("bodies[0].velocity", "fixed = true")),
        Case("a Latin-1 scene file", check(str(latin)), "error", ("UTF-8",)),
        Case("a folder as scene file", check(str(tmp)), "error", ("is a folder",)),
        Case("a missing scene file", check(str(tmp / "nowhere.toml")), "error", ("no such scene file",)),
        Case("an unreachable --scheduler", ["heap", "h2", "--seeds", "2", "--scheduler",
                                           f"tcp://127.0.0.1:{port}"], "error", ("--scheduler", "answers")),
        Case("a malformed --scheduler", ["heap", "h2", "--seeds", "2", "--scheduler", "nowhere"], "error",
             ("--scheduler", "tcp://HOST:PORT")),
        Case("a heap's --dt too large speaks CLI", ["heap", "h1", "--base", "5", "--dt", "1e-4", "--engine",
                                                   "numpy", "--out", str(tmp / "hdt")], "error", ("--dt",)),
        Case("a blow-up in a run speaks CLI", ["run", f("fast", SINGLE.format(x=0, y=0.6e-3)
                                                         + "velocity = [0.0, -40.0]\n"), "--no-film",
                                                 "--no-vtk", "--no-figures", "--out", str(tmp / "fast")],
             "error", ("run.dt",)),
    ]  # fmt: skip
    array = tmp / "array.json"
    array.write_text("[1, 2]")
    cases.append(Case("a JSON array to reference check", ["reference", "check", str(array)], "error",
                      ("is a JSON list", "expected an object")))  # fmt: skip
    unknown = tmp / "unknown.json"
    answers = {"format": "dempoly-reference-answers", "version": 2, "code": "x"}
    unknown.write_text(json.dumps({**answers, "answers": {"no-such-id": {}}}))
    cases.append(Case("an answer for an unknown case id", ["reference", "check", str(unknown)], "error",
                      ("does not have", "no-such-id")))  # fmt: skip
    if os.path.exists("/dev/full"):
        cases.append(Case("a full disk", ["reference", "cases", "-o", "/dev/full"], "error", ("No space",)))
    return cases


def _run(case: Case, capsys, monkeypatch) -> tuple[str, str]:
    """(outcome, the message read) of one case."""
    with monkeypatch.context() as m:
        for k, v in (case.env or {}).items():
            m.setenv(k, v)
        try:
            code = main(case.argv)
        except SystemExit as stop:
            code = stop.code
        except BaseException as error:  # what a user would see as a traceback
            capsys.readouterr()
            return "raw traceback", f"{type(error).__name__}: {error}"
    out, err = capsys.readouterr()
    if code == 0:
        return ("silent acceptance" if case.expect == "error" else "right result"), out + err
    lines = [line for line in err.splitlines() if "error:" in line]
    one_line = len(lines) == 1 and lines[0].startswith("dempoly")
    return ("named error" if code == 2 and one_line else f"exit {code}"), err


def test_fault_cases(tmp_path, capsys, monkeypatch):
    cases = _cases(tmp_path)
    outcomes, wrong = Counter(), []
    table = []
    for case in cases:
        outcome, message = _run(case, capsys, monkeypatch)
        outcomes[outcome] += 1
        expected = "named error" if case.expect == "error" else "right result"
        missing = [s for s in case.says if s not in message]
        python = [w for w in PYTHON_ADVICE if w in message]
        if outcome != expected or missing or python:
            wrong.append(f"{case.name}: {outcome}, missing {missing}, Python advice {python}: {message!r}")
        table.append(f"  {case.name:40s} {outcome:18s} {message.strip().splitlines()[-1][:110]}")
    with capsys.disabled():
        print(f"\ninput faults: {len(cases)} cases: " + ", ".join(f"{n} {k}" for k, n in outcomes.items()))
        print("\n".join(table))
    assert outcomes["raw traceback"] == 0 and outcomes["silent acceptance"] == 0, wrong
    assert not wrong, "\n".join(wrong)


def test_warnings_print_as_one_dempoly_line(tmp_path, capsys):
    path = _file(tmp_path, "warn", BASE + LATTICE)
    assert main(["run", path, "--check", "--set", "run.dt=1.2e-5"]) == 0
    err = capsys.readouterr().err
    warned = [line for line in err.splitlines() if line.strip()]
    assert len(warned) == 1 and warned[0].startswith("dempoly: warning: "), err
    assert "warnings.warn" not in err and "UserWarning" not in err


def test_scene_file_suggest_is_suggest_dt(tmp_path):
    """``dt = "suggest"`` is `suggest_dt` of the scene (the damped stability limit included)."""
    from dempoly.scenefile import load_scene_file

    for gamma in (0.1, 1.0, 3.0):
        spec = load_scene_file(_file(tmp_path, "g", BASE + LATTICE), [f"contact.gamma_n={gamma}"])
        assert spec.dt == dempoly.suggest_dt(spec.scene)


# -- dempoly.overlap's public input (item 5) ---------------------------------------------------------
SQUARE = np.array([[0.0, 0.0], [1e-3, 0.0], [1e-3, 1e-3], [0.0, 1e-3]])


@pytest.mark.parametrize(
    "bad, says",
    [
        (np.array([[0, 0], [2e-3, 1e-3], [0, 2e-3], [0.5e-3, 1e-3]]), "not convex"),  # a dart
        (np.array([[0, 0], [1e-3, np.nan], [0, 1e-3]]), "not finite"),
        (SQUARE[::-1], "clockwise"),
        (np.zeros((2, 2)), "at least 3"),
    ],
)
def test_overlap_checks_its_public_input(bad, says):
    with pytest.raises(InvalidPolygonError, match=says):
        dempoly.overlap(bad, SQUARE)
    with pytest.raises(InvalidPolygonError, match="^Q: "):
        dempoly.overlap(SQUARE, bad)


def test_overlap_of_valid_polygons_is_unchanged():
    # two unit squares shifted by half their side along both axes: the overlap is a quarter of one
    o = dempoly.overlap(SQUARE, SQUARE + 5e-4)
    assert math.isclose(o.area, 0.25e-6, rel_tol=1e-12)


# -- progress off a terminal (item 6) -----------------------------------------------------------------
def test_reporter_prints_steady_lines_off_a_terminal(monkeypatch, capsys):
    monkeypatch.setenv("DEMPOLY_PROGRESS_INTERVAL", "1e-9")
    bar = Reporter(1000, "test run", dt=1e-6, terminal=False)
    for _ in range(4):
        bar.update(250, KE="1e-9 J")
    bar.close()
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 4
    assert lines[1].startswith("dempoly: test run: step 500 of 1,000 (50 %), t = 0.0005 s simulated, ")
    assert "steps/s" in lines[1] and "left" in lines[1] and "KE 1e-9 J" in lines[1]


def test_a_long_simulation_reports_off_a_terminal(monkeypatch, capsys):
    monkeypatch.setenv("DEMPOLY_PROGRESS_INTERVAL", "1e-9")
    scene = dempoly.Scene()
    scene.add_wall([(-2e-3, -1e-3), (2e-3, -1e-3), (2e-3, 0.0), (-2e-3, 0.0)])
    scene.add_body(dempoly.regular_polygon(12, 0.5e-3), (0.0, 0.6e-3))
    sim = dempoly.Simulation(scene, dempoly.suggest_dt(scene), engine="numpy")
    sim.run(steps=1200)  # over 1000 steps: progress by default; stderr is not a terminal under pytest
    lines = [line for line in capsys.readouterr().err.splitlines() if "dempoly: numpy engine: step" in line]
    assert len(lines) == 12 and "step 1,200 of 1,200 (100 %)" in lines[-1]


def test_heartbeat_says_start_beats_and_end(monkeypatch, capsys):
    import time

    monkeypatch.setenv("DEMPOLY_PROGRESS_INTERVAL", "0.05")
    with Heartbeat("compiling something", "once, about 1 s"):
        time.sleep(0.3)
    lines = capsys.readouterr().err.splitlines()
    assert lines[0] == "dempoly: compiling something once, about 1 s ..."
    assert any(line.startswith("dempoly: still compiling something (") for line in lines[1:-1])
    assert lines[-1].startswith("dempoly: compiling something: done in ")


def test_a_bad_progress_interval_is_named(monkeypatch):
    monkeypatch.setenv("DEMPOLY_PROGRESS_INTERVAL", "0")
    with pytest.raises(InvalidParameterError, match="DEMPOLY_PROGRESS_INTERVAL"):
        Reporter(10, "x", terminal=False)


# -- defaults (item 7) ----------------------------------------------------------------------------------
def test_threads_zero_is_a_named_error(monkeypatch):
    compiled = pytest.importorskip("dempoly.engines.compiled")
    monkeypatch.setenv("DEMPOLY_THREADS", "0")
    with pytest.raises(InvalidParameterError, match="DEMPOLY_THREADS = '0'"):
        compiled.set_threads(None)


def test_heap_default_relaxer_is_fire_only_without_friction():
    from dempoly.cli import default_relaxer

    assert default_relaxer(0.0) == "fire"
    assert default_relaxer(0.3) == "dynamic" and default_relaxer(None) == "dynamic"


def test_yes_confirms_a_long_run_but_not_one_that_cannot_fit_or_be_counted():
    from dempoly import run_cost

    long = run_cost.run_cost(10, 1, steps=10**10)  # 1e10 steps of 1.2e-4 s: far above REFUSE_SECONDS
    assert long.seconds > run_cost.REFUSE_SECONDS
    with pytest.raises(InvalidParameterError, match="--yes"):
        run_cost.check_run_cost(long, memory=1e12)
    run_cost.check_run_cost(long, yes=True, memory=1e12)  # confirmed: no error
    huge = run_cost.run_cost(10**9, 0)  # 1e9 bodies of BYTES_PER_BODY: 4 TB
    with pytest.raises(InvalidParameterError, match="cannot fit in memory"):
        run_cost.check_run_cost(huge, yes=True, memory=1e12)
    endless = run_cost.run_cost(1, 0, steps=2 * run_cost.MAX_STEPS)
    with pytest.raises(InvalidParameterError, match="cannot be run"):
        run_cost.check_run_cost(endless, yes=True, memory=1e12)


# -- the estimate of a run's time: measured here, not from an idle machine's constants ---------------
def test_a_measured_step_calibrates_the_estimate_as_a_range():
    """`run_cost.calibrated`: the steps × the measured step, from the bodies at the start to those at the
    end (the model's ratio of a step at N_end to one at N_start, computed here from the constants)."""
    from dempoly import run_cost

    still = run_cost.calibrated(run_cost.run_cost(10, 1, steps=1000), 2e-3, 10, "measured: a test")
    assert still.seconds_low == pytest.approx(still.build_seconds + 1000 * 2e-3, rel=1e-12)
    assert still.seconds == still.seconds_low == still.seconds_high  # no body poured: no spread
    assert "measured: a test" in still.describe() and "with those of the end" not in still.describe()
    poured = run_cost.calibrated(run_cost.run_cost(100, 1, steps=1000), 2e-3, 10, "measured: a test")

    def step(n):  # SECONDS_PER_STEP + N·seconds_per_body_step(N), N = bodies + walls
        (n0, t0), (n1, t1) = run_cost.SECONDS_PER_BODY_STEP
        x = min(max((math.log(n) - math.log(n0)) / (math.log(n1) - math.log(n0)), 0.0), 1.0)
        return run_cost.SECONDS_PER_STEP + n * t0 * (t1 / t0) ** x

    ratio = step(101) / step(11)
    assert ratio > 1
    assert poured.seconds_high - poured.build_seconds == pytest.approx(1000 * 2e-3 * ratio, rel=1e-12)
    assert poured.seconds == pytest.approx(0.5 * (poured.seconds_low + poured.seconds_high), rel=1e-12)
    assert "with the bodies of the start" in poured.describe()


class _Clock:
    """A clock that advances ``tick`` s at every reading: the probe's time without timing anything."""

    def __init__(self, tick: float) -> None:
        self.now, self.tick = 0.0, tick

    def __call__(self) -> float:
        self.now += self.tick
        return self.now


def test_the_probe_times_the_runs_own_steps(tmp_path):
    from dempoly import preflight
    from dempoly.scenefile import load_scene_file

    spec = load_scene_file(_file(tmp_path, "lattice", BASE + LATTICE))
    measured = preflight.probe(spec, clock=_Clock(1.0), budget=0.5)
    # one reading before and one after the first chunk: 1 s over PROBE_CHUNK steps
    assert measured.steps == preflight.PROBE_CHUNK and measured.engine == "numpy"
    assert measured.seconds_per_step == 1.0 / preflight.PROBE_CHUNK
    assert measured.bodies == 9 and "measured" in measured.basis()


def test_a_run_measured_too_long_is_refused_unless_confirmed(tmp_path, capsys, monkeypatch):
    """A scene the idle machine's constants put at seconds, but whose steps are measured at 200 s each
    here (a stand-in clock), is refused as too long without --yes: the refusal uses the measurement."""
    from dempoly import preflight, run_cost

    path = _file(tmp_path, "lattice", BASE + LATTICE)
    monkeypatch.setattr(preflight, "_clock", _Clock(1000.0))  # 1000 s per reading: 200 s a step
    assert main(["run", path, "--check"]) == 2
    err = capsys.readouterr().err
    assert "too long" in err and "measured: 2e+05 ms a step" in err and "--yes" in err, err
    assert main(["run", path, "--check", "--yes"]) == 0
    assert "measured" in capsys.readouterr().out
    spec_cost = run_cost.run_cost(9, 1, steps=426)  # what the constants alone say: well below the limit
    assert spec_cost.seconds < run_cost.REFUSE_SECONDS
