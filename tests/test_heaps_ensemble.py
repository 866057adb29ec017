"""Ensembles (dempoly.heaps.ensemble): the same heap in-process, on a process pool and on a dask
LocalCluster; failures reported with their parameters; Ctrl-C stops everything at once."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from dempoly.heaps import HeapParams, ensemble_params, h2, load, run_jobs

SMALL = {"base": 5, "max_relax_time": 0.02}


def _same_state(folder, heap) -> None:
    loaded = load(folder)
    assert np.array_equal(loaded.sim.state.q, heap.sim.state.q)
    assert np.array_equal(loaded.sim.state.qdot, heap.sim.state.qdot)


def test_seeds_are_streams_of_one_seed_sequence():
    jobs = ensemble_params("h2", 3, seed=7, **SMALL)
    assert [(p.seed, p.stream) for p in jobs] == [(7, 0), (7, 1), (7, 2)]
    assert len({p.label for p in jobs}) == 3
    assert len(ensemble_params("h1", 4, base=7)) == 1  # the lattice is not random


@pytest.mark.parametrize("use_dask", [True, False], ids=["dask-local-cluster", "process-pool"])
def test_bit_identical_in_process_and_on_workers(tmp_path, use_dask):
    if use_dask:
        pytest.importorskip("dask.distributed")
    jobs = ensemble_params("h2", 2, seed=1, **SMALL)
    lines = []
    outcomes = run_jobs(jobs, tmp_path, workers=2, use_dask=use_dask, report=lines.append)
    assert all(o.ok for o in outcomes), [o.error for o in outcomes]
    assert len(lines) == 2 and all("particles" in line for line in lines)  # one line per finished job
    for o in outcomes:
        _same_state(o.folder, h2(o.params))  # in-process
        assert json.loads((o.folder / "summary.json").read_text())["stream"] == o.params.stream


def test_a_failed_job_is_reported_and_the_others_kept(tmp_path):
    good = HeapParams(kind="h2", seed=3, **SMALL)
    # a time step far above the stability limit: the build stops with a named error
    bad = HeapParams(kind="h2", seed=4, dt=1e-4, **SMALL)
    lines = []
    outcomes = run_jobs([good, bad], tmp_path, workers=2, use_dask=False, report=lines.append)
    assert outcomes[0].ok and (outcomes[0].folder / "state.npz").is_file()
    assert not outcomes[1].ok and "TimeStepError" in outcomes[1].error
    assert any("FAILED" in line and "'dt': 0.0001" in line for line in lines)
    # the failure is recorded in the ensemble's folder: a page written later from the records counts it
    # as failed, with its error, not as "not built"; a job never run stays "not built"
    from dempoly.heaps.paper import recorded_outcomes

    never = HeapParams(kind="h2", seed=5, **SMALL)
    found = recorded_outcomes([good, bad, never], tmp_path)
    assert found[0].ok and "TimeStepError" in found[1].error and found[2].error == "not built"
    # the same label with other parameters is not that failure; a later success takes the entry out
    other = HeapParams(kind="h2", seed=4, dt=2e-4, **SMALL)
    assert other.label == bad.label and recorded_outcomes([other], tmp_path)[0].error == "not built"
    from dempoly.heaps.ensemble import record_failure, recorded_failures

    record_failure(tmp_path, bad, None)
    assert recorded_failures(tmp_path) == {}


def test_ctrl_c_stops_heap_all_and_its_workers(tmp_path):
    out = tmp_path / "all"
    cmd = [sys.executable, "-m", "dempoly", "heap", "h2", "--base", "12", "--seeds", "6", "--workers", "2",
           "--out", str(out)]  # fmt: skip
    env = {**os.environ, "DEMPOLY_THREADS": "1"}
    # as from a terminal: a shell that starts a job in the background (nohup, `&` without job control,
    # some CI runners) leaves SIGINT ignored, and Python then never turns it into KeyboardInterrupt
    proc = subprocess.Popen(
        cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )  # fmt: skip
    deadline = time.monotonic() + 240
    while proc.poll() is None and time.monotonic() < deadline:
        if any((d / "summary.json").exists() for d in out.glob("h2-*")):
            break
        time.sleep(0.1)
    assert proc.poll() is None, "all jobs ended before the interrupt: make them longer"
    finished_before = {d.name for d in out.glob("h2-*") if (d / "summary.json").exists()}
    workers = _descendants(proc.pid)
    assert workers, "the jobs run in worker processes"
    proc.send_signal(signal.SIGINT)  # to the main process only (a terminal's Ctrl-C reaches all)
    _, err = proc.communicate(timeout=60)  # at once: the queued builds would take minutes
    # at once: no running job goes on to finish (a base-12 build takes 20 s and more), whatever the load
    assert proc.returncode == 130, err
    time.sleep(0.5)
    assert not [p for p in workers if _alive(p)], "worker processes outlived the interrupt"
    assert "interrupted" in err
    kept = {d.name for d in out.glob("h2-*") if (d / "summary.json").exists()}
    assert kept == finished_before, "a job finished after the interrupt"
    time.sleep(1.0)
    # no worker is left computing: nothing is written after the interrupt
    marks = {p: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file()}
    time.sleep(3.0)
    assert marks == {p: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file()}


def test_a_blow_up_in_a_worker_comes_back_named(tmp_path):
    import pickle

    from dempoly import SimulationBlowUp

    e = pickle.loads(
        pickle.dumps(SimulationBlowUp("step 3: overlap", step=3, bodies=(1, 2), cause="overlap"))
    )
    assert (str(e), e.step, e.bodies, e.cause) == ("step 3: overlap", 3, (1, 2), "overlap")
    # t_c/10 blows up in a heap (benchmarks/heap_dt.py): the job fails, the pool and the other job go on
    good = HeapParams(kind="h2", seed=3, **SMALL)
    bad = HeapParams(kind="h2", seed=5, dt_fraction=0.1, base=8, max_relax_time=0.05)
    outcomes = run_jobs([bad, good], tmp_path, workers=1, use_dask=False, report=None)
    assert outcomes[1].ok
    assert not outcomes[0].ok and "SimulationBlowUp" in outcomes[0].error


def _descendants(pid: int) -> list[int]:
    """PIDs of the processes below ``pid`` (from /proc: Linux)."""
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        for task in os.listdir(f"/proc/{p}/task"):
            with open(f"/proc/{p}/task/{task}/children") as f:
                kids = [int(k) for k in f.read().split()]
            out += kids
            todo += kids
    return out


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split()[2] != "Z"
    except FileNotFoundError:
        return False
