"""Runs that survive interruption (dempoly.heaps.checkpoint, .output): staged output, checkpoints, resume."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from dempoly import InvalidParameterError
from dempoly.heaps import Checkpoint, HeapParams, check_output_dir, h1, h2, save, staged

# h2 at base 6 pours ~20 particles and relaxes in ~3 s on one core: long enough to be killed mid-way
PARAMS = HeapParams(kind="h2", base=6, seed=4, max_relax_time=0.05)


def _same(a, b) -> None:
    assert a.sim.state.step == b.sim.state.step
    for name in ("q", "qdot"):
        assert np.array_equal(getattr(a.sim.state, name), getattr(b.sim.state, name)), name
    assert np.array_equal(a.sim.state.extra["gear_r2_r5"], b.sim.state.extra["gear_r2_r5"])
    assert np.array_equal(a.sim.state.history.xi, b.sim.state.history.xi)


@pytest.fixture(scope="module")
def uninterrupted():
    return h2(PARAMS)


def test_checkpoints_change_nothing(tmp_path, uninterrupted):
    ck = Checkpoint(tmp_path / "ck", PARAMS, every_s=0.0)  # at every opportunity
    heap = h2(PARAMS, checkpoint=ck)
    assert ck.saved > 10
    _same(heap, uninterrupted)
    # one state file is kept beside the index, the older ones are removed
    assert len(list((tmp_path / "ck").glob("state-*.npz"))) == 1


@pytest.mark.parametrize("phase", ["pour", "relax"])
def test_resume_from_each_phase_is_bit_identical(tmp_path, uninterrupted, phase):
    """Stop at the first checkpoint of ``phase`` (as a kill would), resume, compare."""

    class Stop(Exception):
        pass

    class StopAt(Checkpoint):
        def save(self, sim, at, progress):
            path = super().save(sim, at, progress)
            if at == phase:
                raise Stop
            return path

    folder = tmp_path / "ck"
    with pytest.raises(Stop):
        h2(PARAMS, checkpoint=StopAt(folder, PARAMS, every_s=0.0))
    assert json.loads((folder / "checkpoint.json").read_text())["phase"] == phase
    resumed = h2(PARAMS, checkpoint=Checkpoint(folder, PARAMS), resume=True)
    _same(resumed, uninterrupted)


def test_resume_refuses_other_parameters(tmp_path):
    folder = tmp_path / "ck"
    Checkpoint(folder, PARAMS, every_s=0.0).save(h1(base=4).sim, "relax", {})
    other = PARAMS.replace(seed=5)
    with pytest.raises(InvalidParameterError, match="seed"):
        h2(other, checkpoint=Checkpoint(folder, other), resume=True)


def test_sigkill_after_first_checkpoint_then_resume(tmp_path, uninterrupted):
    out = tmp_path / "run"
    # 0.05 s does not relax it: without --accept-unrelaxed the exit status would be 3. Checkpoints at
    # every opportunity (0 s): the first comes within the pour's first steps, however fast the machine
    # (every 0.5 s of wall time, a free machine finished the whole build before the first one)
    cmd = [sys.executable, "-m", "dempoly", "heap", "h2", "--base", "6", "--seed", "4",
           "--max-relax-time", "0.05", "--checkpoint-every", "0", "--out", str(out),
           "--accept-unrelaxed"]  # fmt: skip
    env = {**os.environ, "DEMPOLY_THREADS": "1"}
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    index = out / ".checkpoint" / "checkpoint.json"
    deadline = time.monotonic() + 120
    while not index.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert proc.poll() is None, "the run ended before its first checkpoint: make it longer"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not (out / "state.npz").exists()  # nothing of the result was written
    done = subprocess.run([*cmd, "--resume"], env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "resuming" in done.stdout
    from dempoly.heaps import load

    _same(load(out), uninterrupted)
    assert not (out / ".checkpoint").exists()


def test_removal_takes_what_a_save_killed_half_way_left(tmp_path):
    """A process killed during a save leaves a new state the index does not name yet, or the index's own
    temporary file: the finished build's removal takes them too, and the folder (seen once in CI: the
    SIGKILL test above found `.checkpoint` still there after its resumed build)."""
    from dempoly.jobs.run_checkpoint import RunCheckpoint

    for folder, checkpoint in (
        (tmp_path / "heap", Checkpoint(tmp_path / "heap", PARAMS, every_s=0.0)),
        (tmp_path / "run", RunCheckpoint(tmp_path / "run", "identity", every_s=0.0)),
    ):
        folder.mkdir()
        checkpoint.index.write_text("{}")
        for name in ("state-000007.npz", ".checkpoint.json.x1y2.tmp", ".state-000008.npz.z3.tmp"):
            (folder / name).write_bytes(b"half")
        checkpoint.remove()
        assert not folder.exists(), sorted(p.name for p in folder.iterdir())


def test_staged_output_leaves_old_files_on_failure(tmp_path):
    (tmp_path / "summary.json").write_text("old")
    with pytest.raises(RuntimeError), staged(tmp_path) as stage:
        (stage / "summary.json").write_text("new")
        raise RuntimeError("killed half-way")
    assert (tmp_path / "summary.json").read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]  # no staging folder left


def test_save_replaces_every_file(tmp_path):
    heap = h1(base=4)
    first = save(heap, tmp_path)
    before = {k: p.stat().st_mtime_ns for k, p in first.items()}
    time.sleep(0.01)
    second = save(heap, tmp_path)
    assert all(p.stat().st_size > 0 for p in second.values())
    assert all(second[k].stat().st_mtime_ns > before[k] for k in before)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".staging")]


def test_out_checked_before_any_work(tmp_path):
    afile = tmp_path / "a-file"
    afile.write_text("")
    with pytest.raises(InvalidParameterError, match="is a file"):
        check_output_dir(afile)
    done = subprocess.run(
        [sys.executable, "-m", "dempoly", "heap", "h2", "--base", "30", "--out", str(afile)],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert done.returncode != 0
    assert "is a file" in done.stderr
    # refused before the build: its first line ("dempoly … heap h2: base 30, …") is never printed
    assert "heap h2: base" not in done.stdout


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write into a read-only folder")
def test_out_unwritable(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        with pytest.raises(InvalidParameterError, match="cannot write"):
            check_output_dir(locked / "inside")
    finally:
        locked.chmod(0o700)


def test_unwritable_out_is_refused_even_as_root(tmp_path):
    # a folder below a file cannot be created by anyone
    afile = tmp_path / "f"
    afile.write_text("")
    with pytest.raises(InvalidParameterError, match="cannot write"):
        check_output_dir(Path(afile) / "sub")
