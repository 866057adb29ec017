"""Faults of files, folders and interrupts (dempoly.outdir, dempoly.run_checkpoint, dempoly.io, the CLI).

Each case ends in one of two outcomes that count: the right result (a resume that is byte-identical to
an uninterrupted run, a damaged result rebuilt) or a named one-line error. A raw traceback or a silent
acceptance fails the case. The counts of cases and outcomes are printed at the end of the module.
"""

from __future__ import annotations

import collections
import contextlib
import io
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from dempoly import Simulation, outdir
from dempoly.cli import main
from dempoly.errors import OutputLockedError, StateFileError
from dempoly.film import FrameRecorder, load_frames
from dempoly.heaps import Checkpoint, HeapParams, load
from dempoly.heaps.ensemble import examine
from dempoly.run_checkpoint import RunCheckpoint

OUTCOMES: collections.Counter = collections.Counter()
# The numpy engine: no compile (a cold numba compile in this process took 4.6 min on a loaded machine,
# most of this suite's time); a heap of ~10 bodies and 1000 steps is about a second on it.
HEAP_ENGINE = "numpy"
ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "DEMPOLY_THREADS": "1", "PYTHONPATH": str(ROOT)}


def _default_sigint() -> None:
    # as from a terminal: a shell that starts the test run in the background (nohup, `&` without job
    # control, some CI runners) leaves SIGINT ignored in every child, and Python then never turns the
    # signal these tests send into KeyboardInterrupt: the run would go on to its end
    signal.signal(signal.SIGINT, signal.SIG_DFL)


# A floor, four hexagons on it and four pentagons poured from above (the pour draws random numbers: a
# resume must restore the generator too). dt = t_c/20 (the heaps' step): ~850 steps on the reference
# engine, about a second on an idle core (most of this suite's time is such runs: keep them short).
SCENE = """
version = 1
name = "fault pour"
[contact]
Y = 1e7
mu = 0.5
[run]
duration = 0.006
dt = "suggest"
dt_fraction = 0.05
engine = "reference"
seed = 3
[[walls]]
shape = "box"
center = [0.0, -1e-3]
size = [20e-3, 2e-3]
[[bodies]]
placement = "lattice"
sides = 6
radius = 1e-3
origin = [-4e-3, 1.05e-3]
rows = 1
columns = 4
[[bodies]]
placement = "pour"
sides = 5
radius = 0.8e-3
count = 4
source = [0.5e-3, 8e-3]
interval = 0.0015
spread = 1e-3
[output]
frames = 10
vtk = true
film = ""
figures = false
[measures]
mean_velocity_x = true
mean_displacement_x = true
"""


@pytest.fixture(scope="module", autouse=True)
def _report(request):
    yield
    total = sum(OUTCOMES.values())
    lines = [f"fault suite (files and interrupts): {total} cases"]
    lines += [f"  {n:3d}  {what}" for what, n in sorted(OUTCOMES.items())]
    capture = request.config.pluginmanager.getplugin("capturemanager")
    with capture.global_and_fixture_disabled():  # printed also when the suite passes
        print("\n" + "\n".join(lines))


def _count(kind: str, outcome: str) -> None:
    OUTCOMES[f"{kind}: {outcome}"] += 1


def _one_line_error(err: str, status: int, expect: int = 2) -> str:
    """The stderr of a named error: one line, no traceback, the exit status ``expect``."""
    assert "Traceback" not in err, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert status == expect, (status, err)
    assert len(lines) == 1, err
    return lines[0]


@pytest.fixture(scope="module")
def scene(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("scene") / "pour.toml"
    path.write_text(SCENE)
    return path


def _main(*args: str) -> tuple[int, str, str]:
    """``dempoly ARGS`` in this process (no interpreter to start: a second or more on a loaded machine):
    its exit status, stdout and stderr."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = main(list(args))
        except SystemExit as stop:
            status = int(stop.code)
    return status, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def reference_run(scene, tmp_path_factory) -> Path:
    """The uninterrupted run (no checkpoints)."""
    out = tmp_path_factory.mktemp("reference") / "run"
    status, said, err = _main("run", str(scene), "--out", str(out))
    assert status == 0, err
    (out.parent / "stdout.txt").write_text(said)
    return out


# -- interrupts at random points, then resume ---------------------------------------------------------
@pytest.mark.parametrize(
    "sig, seed", [(signal.SIGINT, 1), (signal.SIGINT, 2), (signal.SIGKILL, 3), (signal.SIGKILL, 4)]
)
def test_interrupt_then_resume_is_byte_identical(scene, reference_run, tmp_path, sig, seed):
    out = tmp_path / "run"
    cmd = ["run", str(scene), "--out", str(out), "--checkpoint-every", "0"]
    proc = subprocess.Popen([sys.executable, "-m", "dempoly", *cmd], env=ENV, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=_default_sigint)  # fmt: skip
    index = out / ".checkpoint" / "checkpoint.json"
    deadline = time.monotonic() + 120
    while not index.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    assert proc.poll() is None, "the run ended before its first checkpoint: make the scene longer"
    time.sleep(random.Random(seed).uniform(0.0, 0.25))  # a random point after the first checkpoint
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    if proc.returncode == 0:  # it finished before the signal came: nothing was interrupted
        _count(f"{sig.name} during a run", "finished before the signal (no interrupt to test)")
    elif sig == signal.SIGINT:
        line = _one_line_error(err, proc.returncode, expect=130)
        assert "interrupted" in line and "--resume" in line, line
        assert index.exists()  # what finished is kept
    else:
        assert proc.returncode == -signal.SIGKILL
    status, _, err = _main(*cmd[:-2], "--resume")  # resumed in this process: no start-up to wait for
    assert status == 0, err
    assert "Traceback" not in err
    for name in ("state.npz", "frames.npz"):
        assert (out / name).read_bytes() == (reference_run / name).read_bytes(), name
    assert sorted(p.name for p in (out / "vtk").iterdir()) == sorted(
        p.name for p in (reference_run / "vtk").iterdir()
    )
    ours = json.loads((out / "summary.json").read_text())
    theirs = json.loads((reference_run / "summary.json").read_text())
    assert ours["series"] == theirs["series"] and ours["measures"] == theirs["measures"]
    assert not (out / ".checkpoint").exists() and not (out / outdir.LOCK_NAME).exists()
    assert outdir.verify(out, "run").finished
    _count(f"{sig.name} during a run", "resumed byte-identically")


# A Ctrl-C as the interpreter shuts down, after the command has said and written everything (the exit
# handlers run then): once such a signal killed a finished run (status -2, no word), as the interrupt test
# above saw in CI when its random point fell after the run's end. The command that ends normally and the
# one that ends by SystemExit (argparse's --version) both keep their status.
@pytest.mark.parametrize("args, status", [(["run", "no-such-scene.toml"], 2), (["--version"], 0)])
def test_ctrl_c_during_the_shutdown_keeps_the_exit_status(tmp_path, args, status):
    code = (
        "import atexit, os, runpy, signal, sys; "
        "atexit.register(lambda: os.kill(os.getpid(), signal.SIGINT)); "
        f"sys.argv = ['dempoly', *{args!r}]; "
        "runpy.run_module('dempoly', run_name='__main__', alter_sys=True)"
    )
    proc = subprocess.run([sys.executable, "-c", code], env=ENV, cwd=tmp_path, capture_output=True,
                          text=True, timeout=120, preexec_fn=_default_sigint)  # fmt: skip
    assert proc.returncode == status, (proc.returncode, proc.stderr)
    assert "KeyboardInterrupt" not in proc.stderr and "Traceback" not in proc.stderr, proc.stderr


def test_ctrl_c_after_the_run_finished_says_so(reference_run, tmp_path, capsys):
    """A Ctrl-C between the run's last file and its last printed line: the outputs are complete, and the
    message says that (not "a new run starts afresh"), with status 0; a folder without a checkpoint or a
    finished result of this scene gets the afresh line and 130."""
    import tomllib

    from dempoly.cli.scenes import _interrupted_run

    raw = tomllib.loads(SCENE)
    assert _interrupted_run(reference_run, raw) == 0
    assert "had finished" in capsys.readouterr().err
    assert _interrupted_run(tmp_path / "nothing", raw) == 130
    assert "starts afresh" in capsys.readouterr().err
    # a finished run of another scene in the folder (a Ctrl-C before a new run cleared it) is not this one's
    other = {**raw, "run": {**raw["run"], "seed": 4}}
    assert _interrupted_run(reference_run, other) == 130
    assert "had finished" not in capsys.readouterr().err


def test_ctrl_c_of_an_ensemble_is_one_line(tmp_path):
    """`heap --seeds` stopped while its workers start or build: one line, exit 130, no traceback (dask's
    and tornado's shutdown once raced with the cancelled tasks: a NameError traceback after the line)."""
    out = tmp_path / "seeds"
    cmd = [sys.executable, "-m", "dempoly", "heap", "h2", "--base", "6", "--seeds", "2", "--workers", "2",
           "--max-relax-time", "0.05", "--accept-unrelaxed", "--out", str(out)]  # fmt: skip
    proc = subprocess.Popen(cmd, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_default_sigint)  # fmt: skip
    assert "heap(s) on" in proc.stdout.readline()  # the pool or cluster is starting
    time.sleep(random.Random(5).uniform(1.0, 4.0))
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    line = _one_line_error(err, proc.returncode, expect=130)
    assert "interrupted" in line and "--resume" in line, line
    assert not (out / outdir.LOCK_NAME).exists()
    _count("Ctrl-C of heap --seeds", "one line, exit 130")


def test_ctrl_c_of_a_single_heap_is_one_line_and_resumes(tmp_path):
    out = tmp_path / "h1"
    cmd = ["heap", "h1", "--base", "4", "--engine", "reference", "--max-relax-time", "0.008",
           "--checkpoint-every", "0", "--accept-unrelaxed", "--out", str(out)]  # fmt: skip
    proc = subprocess.Popen([sys.executable, "-m", "dempoly", *cmd], env=ENV, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=_default_sigint)  # fmt: skip
    index = out / ".checkpoint" / "checkpoint.json"
    deadline = time.monotonic() + 120
    while not index.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    if proc.returncode == 0:
        _count("SIGINT during a heap", "finished before the signal (no interrupt to test)")
    else:
        line = _one_line_error(err, proc.returncode, expect=130)
        assert "interrupted" in line and "--resume" in line, line
    status, _, err = _main(*cmd, "--resume")
    assert status == 0 and "Traceback" not in err, err
    assert outdir.verify(out, "heap").finished
    _count("SIGINT during a heap", "one line, exit 130, resumed")


def test_resume_refuses_a_finished_run_of_another_scene(scene, reference_run, tmp_path, capsys):
    run = tmp_path / "run"
    shutil.copytree(reference_run, run)
    before = {p.name: p.read_bytes() for p in run.iterdir() if p.is_file()}
    assert main(["run", str(scene), "--out", str(run), "--resume", "--set", "run.seed=9"]) == 2
    err = capsys.readouterr().err
    assert "another scene" in err and "never replaces" in err, err
    assert {p.name: p.read_bytes() for p in run.iterdir() if p.is_file()} == before
    _count("run --resume of another scene on a finished run", "refused, nothing replaced")


def test_the_series_end_with_the_final_state(reference_run):
    """The frame, VTK and measure series include the final state; the header's step count is right."""
    summary = json.loads((reference_run / "summary.json").read_text())
    sim = Simulation.load(reference_run / "state.npz")
    assert summary["steps"] == sim.state.step
    said = (reference_run.parent / "stdout.txt").read_text().splitlines()[0]
    assert f"({sim.state.step} steps)" in said, said  # the first line announces the steps it runs
    assert summary["series"]["time"][-1] == sim.time
    frames = load_frames(reference_run / "frames.npz")
    assert frames.times[-1] == sim.time and np.array_equal(frames.q[-1], sim.state.q)
    pvd = (reference_run / "vtk" / "particles.pvd").read_text()
    assert f'timestep="{sim.time!r}"' in pvd
    _count("series of a run", "end at the final state")


# -- two runs into one folder, and a stale lock -------------------------------------------------------
def test_a_second_run_into_a_locked_folder_is_refused_then_a_stale_lock_is_taken_over(scene, tmp_path):
    out = tmp_path / "run"
    # long enough to outlast the second run's start (it is killed)
    first = subprocess.Popen([sys.executable, "-m", "dempoly", "run", str(scene), "--out", str(out), "--set",
                              "run.duration=0.1"], env=ENV, stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)  # fmt: skip
    deadline = time.monotonic() + 60
    while outdir.holder_of(out) is None and time.monotonic() < deadline:
        time.sleep(0.02)
    try:  # the second and third runs in this process: the lock is the kernel's, per open file
        status, _, err = _main("run", str(scene), "--out", str(out), "--set", "run.seed=4")
        line = _one_line_error(err, status)
        assert "in use by another dempoly run" in line and f"pid {first.pid}" in line, line
        assert "dempoly run" in line and "started" in line
        _count("two runs into one --out", "second refused, naming the holder")
    finally:
        first.kill()  # as kill -9: its lock file stays behind, stale
        first.wait()
    assert (out / outdir.LOCK_NAME).exists()
    status, _, err = _main("run", str(scene), "--out", str(out), "--set", "run.duration=0.001")
    assert status == 0, err
    assert "taking over the lock" in err and f"pid {first.pid}" in err
    _count("stale lock of a killed run", "taken over with a message")


def test_a_heap_into_a_folder_another_process_holds_is_refused(tmp_path, capsys):
    out = tmp_path / "heap"
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time; from dempoly import outdir\n"
         f"with outdir.lock({str(out)!r}, command='holder'):\n    print('held', flush=True); time.sleep(60)"],
        env=ENV, stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(OutputLockedError, match=f"pid {holder.pid}.*'holder'"):
            with outdir.lock(out):
                pass
        assert main(["heap", "h1", "--base", "4", "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert "in use by another dempoly run" in err and f"pid {holder.pid}" in err
        _count("heap into a held --out", "refused before any work")
    finally:
        holder.kill()
        holder.wait()


# -- truncated and edited files of every kind ---------------------------------------------------------
def _heap_args(out: Path, *more: str, base: str = "4") -> list[str]:
    """`dempoly heap h1` at the smallest base, relaxed for 3 ms only (1000 steps, about a second)."""
    return ["heap", "h1", "--base", base, "--engine", HEAP_ENGINE, "--max-relax-time", "0.003",
            "--out", str(out), *more]  # fmt: skip


@pytest.fixture(scope="module")
def heap_folder(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("heap") / "h1"
    assert main(_heap_args(out, "--accept-unrelaxed")) == 0
    return out


@pytest.fixture(scope="module")
def frames_file(tmp_path_factory) -> Path:
    from dempoly.testing.scenes import moving_wall_scene

    sim = Simulation(moving_wall_scene(), 2e-6, engine="numpy")
    recorder = FrameRecorder()
    recorder(sim)
    sim.add_observer(recorder, every=20)
    sim.run(steps=60)
    return recorder.save(tmp_path_factory.mktemp("frames") / "frames.npz")


def _readers(heap_folder: Path, frames_file: Path) -> dict:
    return {
        "state.npz": (heap_folder / "state.npz", Simulation.load),
        "frames.npz": (frames_file, load_frames),
        "summary.json": (heap_folder / "summary.json", lambda p: load(p.parent)),
        "manifest.json": (heap_folder / "manifest.json", lambda p: outdir.read_manifest(p.parent)),
    }


@pytest.mark.parametrize("kind", ["state.npz", "frames.npz", "summary.json", "manifest.json"])
@pytest.mark.parametrize("keep", [0.0, 0.1, 0.5, 0.9, -1])
def test_a_truncated_file_is_a_named_error(heap_folder, frames_file, tmp_path, kind, keep):
    source, reader = _readers(heap_folder, frames_file)[kind]
    folder = tmp_path / "copy"
    shutil.copytree(source.parent, folder)
    path = folder / source.name
    data = path.read_bytes()
    n = len(data) - 1 if keep == -1 else int(keep * len(data))
    path.write_bytes(data[:n])
    with pytest.raises(StateFileError) as caught:
        reader(path)
    assert str(path) in str(caught.value)
    _count(f"truncated {kind}", "StateFileError naming the file")


@pytest.mark.parametrize("name", ["state.npz", "profiles.json", "summary.json", "manifest.json"])
@pytest.mark.parametrize("how", ["truncated", "edited"])
def test_resume_rebuilds_a_damaged_heap_and_says_why(heap_folder, tmp_path, capsys, name, how):
    folder = tmp_path / "h1"
    shutil.copytree(heap_folder, folder)
    path = folder / name
    if how == "truncated":
        path.write_bytes(path.read_bytes()[: len(path.read_bytes()) // 2])
    elif name == "manifest.json":  # a size that no longer matches its file
        manifest = json.loads(path.read_text())
        manifest["files"]["state.npz"]["bytes"] += 1
        path.write_text(json.dumps(manifest))
    else:  # an edit that keeps the file valid JSON or a valid zip of the same size
        data = bytearray(path.read_bytes())
        k = data.rfind(b"1") if name.endswith(".json") else len(data) // 2
        data[k] = ord("2") if name.endswith(".json") else data[k] ^ 0x01
        path.write_bytes(bytes(data))
    params = HeapParams.from_dict(json.loads((heap_folder / "summary.json").read_text())["parameters"])
    status, summary, reason = examine(folder, params)
    assert status == "damaged" and summary is None, (status, reason)
    assert reason
    assert main(_heap_args(folder, "--resume", "--accept-unrelaxed")) == 0
    said = capsys.readouterr().out
    assert "it is built again" in said
    assert examine(folder, params)[0] == "finished"
    _count(f"{name} {how}, under --resume", "rebuilt, the message says which file and why")


def test_resume_never_replaces_a_finished_heap_of_other_parameters(heap_folder, tmp_path, capsys):
    folder = tmp_path / "h1"
    shutil.copytree(heap_folder, folder)
    before = {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()}
    assert main(_heap_args(folder, "--resume", base="5")) == 2
    err = capsys.readouterr().err
    assert "other parameters" in err and "base: 4 there, 5 asked" in err, err
    assert {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()} == before
    _count("heap --resume --base 5 on a finished base 4", "refused, naming the parameter")
    # the same parameters: kept as they are, nothing built
    assert main(_heap_args(folder, "--resume", "--accept-unrelaxed")) == 0
    assert "nothing to build" in capsys.readouterr().out
    assert {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()} == before
    _count("heap --resume on its own finished folder", "kept, nothing built")


@pytest.mark.parametrize("edit", ["phase", "truncate", "state"])
def test_a_damaged_heap_checkpoint_is_dropped_with_a_message(heap_folder, tmp_path, capsys, edit):
    folder = tmp_path / "h1"
    params = HeapParams.from_dict(json.loads((heap_folder / "summary.json").read_text())["parameters"])
    ck = Checkpoint(folder / ".checkpoint", params, every_s=0.0)
    ck.save(Simulation.load(heap_folder / "state.npz"), "relax", {"relax_start": 0.0})
    if edit == "phase":
        data = json.loads(ck.index.read_text())
        data["phase"] = "pour"
        ck.index.write_text(json.dumps(data))
    elif edit == "truncate":
        ck.index.write_bytes(ck.index.read_bytes()[:40])
    else:
        state = next(ck.folder.glob("state-*.npz"))
        state.write_bytes(state.read_bytes()[:100])
    assert ck.problem() is not None
    with pytest.raises(StateFileError, match="damaged"):
        ck.load()
    assert main(_heap_args(folder, "--resume", "--accept-unrelaxed")) == 0
    assert "is damaged" in capsys.readouterr().out
    _count(f"heap checkpoint, {edit}", "dropped with a message, built afresh")


def test_a_damaged_run_checkpoint_is_found(tmp_path):
    from dempoly.testing.scenes import moving_wall_scene

    s = Simulation(moving_wall_scene(), 2e-6, engine="numpy")
    recorder = FrameRecorder()
    recorder(s)
    ck = RunCheckpoint(tmp_path / ".checkpoint", "identity", every_s=0.0)
    ck.save(s, recorder, {"series": {}})
    assert ck.problem() is None
    data = json.loads(ck.index.read_text())
    data["step"] = 7
    ck.index.write_text(json.dumps(data))
    assert "digest" in ck.problem()
    with pytest.raises(StateFileError, match="damaged"):
        ck.load()
    _count("run checkpoint edited", "found by its digest")


# -- frames files -------------------------------------------------------------------------------------
def _rewrite(src: Path, dst: Path, change) -> Path:
    from dempoly.io import npz_bytes

    with np.load(src, allow_pickle=False) as z:
        members = {k: z[k] for k in z.files}
    change(members)
    dst.write_bytes(npz_bytes(members))
    return dst


@pytest.mark.parametrize("fault", ["nan", "reversed", "member", "no-header", "count"])
def test_a_bad_frames_file_is_a_named_error(frames_file, tmp_path, fault):
    def change(m):
        if fault == "nan":
            m["q_00001"] = m["q_00001"].copy()
            m["q_00001"][0, 0] = np.nan
        elif fault == "reversed":
            m["times"] = m["times"][::-1].copy()
        elif fault == "member":
            del m["fn_00002"]
        elif fault == "no-header":
            del m["header"]
        else:
            header = json.loads(str(m["header"]))
            m["header"] = np.array(json.dumps({**header, "frames": 99}))

    path = _rewrite(frames_file, tmp_path / "frames.npz", change)
    with pytest.raises(StateFileError):
        load_frames(path)
    _count(f"frames.npz, {fault}", "StateFileError")


def test_vtk_of_a_frames_file_says_what_it_is(frames_file, capsys):
    assert main(["vtk", str(frames_file)]) == 2
    err = capsys.readouterr().err
    assert "not written by dempoly" not in err and "frames" in err and "dempoly animate" in err, err
    _count("dempoly vtk FRAMES.npz", "named error: it is a film's frames, use animate")


# -- no command writes into a folder another owns; stale outputs -------------------------------------
def test_vtk_never_replaces_a_runs_series(reference_run, tmp_path, capsys):
    run = tmp_path / "run"
    shutil.copytree(reference_run, run)
    series = {p.name: p.read_bytes() for p in (run / "vtk").iterdir()}
    assert main(["vtk", str(run / "state.npz")]) == 0
    assert (run / "state-vtk" / "particles.pvd").is_file()
    assert {p.name: p.read_bytes() for p in (run / "vtk").iterdir()} == series
    assert main(["vtk", str(run / "state.npz")]) == 0  # its own folder again: rewritten
    assert main(["vtk", str(run / "state.npz"), "-o", str(run / "vtk")]) == 2
    assert "another ParaView series" in capsys.readouterr().err
    assert main(["vtk", str(run / "state.npz"), "-o", str(run / "summary.json")]) == 2
    assert "is a file" in capsys.readouterr().err
    results = {p.name: p.read_bytes() for p in run.iterdir() if p.is_file()}
    assert main(["vtk", str(run / "state.npz"), "-o", str(run)]) == 2  # the run's own folder
    assert "holds the finished result of 'dempoly run'" in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in run.iterdir() if p.is_file()} == results
    assert {p.name: p.read_bytes() for p in (run / "vtk").iterdir()} == series
    _count("dempoly vtk beside a run", "a folder of its own; the run's series untouched")


def test_a_run_into_a_heaps_folder_is_refused(scene, heap_folder, tmp_path, capsys):
    folder = tmp_path / "h1"
    shutil.copytree(heap_folder, folder)
    before = {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()}
    assert main(["run", str(scene), "--out", str(folder)]) == 2
    assert "holds the finished result of 'dempoly heap'" in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()} == before
    _count("dempoly run --out HEAP_FOLDER", "refused, the heap untouched")


def test_a_new_run_removes_the_stale_outputs_of_the_last(scene, tmp_path):
    out = tmp_path / "run"
    assert _main("run", str(scene), "--out", str(out), "--set", "run.duration=0.002")[0] == 0
    before = len(list((out / "vtk").glob("particles_*.vtu")))
    (out / "notes.txt").write_text("mine")  # not dempoly's: never touched
    status, _, err = _main("run", str(scene), "--out", str(out), "--set", "run.duration=0.002",
                           "--set", "output.frames=2")  # fmt: skip
    assert status == 0, err
    frames = len(json.loads((out / "summary.json").read_text())["series"]["time"])
    assert before > frames >= 3  # t = 0, one frame, the final state
    assert len(list((out / "vtk").glob("particles_*.vtu"))) == frames  # no stale frame of the first run
    assert (out / "notes.txt").read_text() == "mine"
    assert outdir.verify(out, "run").finished
    mask = outdir.file_mode()
    for path in out.rglob("*"):
        if path.is_file() and path.name != "notes.txt":
            assert path.stat().st_mode & 0o777 == mask, path
    _count("a run into the --out of an earlier one", "stale frames removed, modes the umask's")


def test_animate_creates_the_films_folder(frames_file, tmp_path):
    pytest.importorskip("imageio")
    out = tmp_path / "missing" / "dir" / "a.gif"
    assert main(["animate", str(frames_file), "-o", str(out), "--no-forces"]) == 0
    assert out.is_file() and not list(out.parent.glob(".*partial*"))
    _count("animate -o missing/dir/a.gif", "folder created, film written")


# -- a full disk --------------------------------------------------------------------------------------
@pytest.fixture
def small_disk(tmp_path):
    mount = tmp_path / "small"
    mount.mkdir()
    made = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mount)],
                          capture_output=True)  # fmt: skip
    if made.returncode != 0:
        pytest.skip("cannot mount a small tmpfs here (needs root)")
    try:
        yield mount
    finally:
        subprocess.run(["umount", str(mount)], capture_output=True)


def test_a_full_disk_is_a_named_error_and_leaves_no_partial_file(small_disk, frames_file, capsys):
    from dempoly.testing.scenes import moving_wall_scene

    with (small_disk / "filler").open("wb", buffering=0) as filler:  # the disk made full
        with pytest.raises(OSError, match="No space left"):
            for _ in range(100):
                filler.write(b"\0" * 4096)
    sim = Simulation(moving_wall_scene(), 2e-6, engine="numpy")
    with pytest.raises(StateFileError, match="No space left"):
        sim.save(small_disk / "state.npz")
    assert sorted(p.name for p in small_disk.iterdir()) == ["filler"]
    _count("state.npz onto a full disk", "StateFileError, no partial file")
    assert main(["vtk", str(frames_file.parent / "missing.npz"), "-o", str(small_disk / "v")]) == 2
    capsys.readouterr()
    src = small_disk.parent / "state.npz"
    sim.save(src)
    status = main(["vtk", str(src), "-o", str(small_disk / "v")])
    err = capsys.readouterr().err
    assert status == 2 and "Traceback" not in err and "No space left" in err, (status, err)
    _count("dempoly vtk onto a full disk", "named one-line error")
