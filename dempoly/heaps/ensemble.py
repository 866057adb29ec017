"""Many heaps at once: one job per (heap, μ, seed), on dask.distributed or a local process pool.

On one machine the jobs run on a `dask.distributed.LocalCluster` of one worker process per core, each
with one numba thread; with ``scheduler`` (or ``DASK_SCHEDULER_ADDRESS``) on an existing cluster, e.g.
one started by dask-jobqueue on a batch system (the workers must see the output folder: a shared file
system). Without dask installed, a local process pool does the same. Each job builds its heap and
writes its own folder (`dempoly.heaps.save`) as it finishes, with checkpoints while it runs; a failed
job is reported with its parameters and costs nothing of the others. A heap is a pure function of its
`HeapParams`, so a job gives the same heap bit for bit in-process, on the local cluster or a remote one.
Seeds of an ensemble come from `numpy.random.SeedSequence`: member k of an ensemble with seed s uses
the k-th child of ``SeedSequence(s)`` (``HeapParams(seed=s, stream=k)``).
"""

from __future__ import annotations

import contextlib
import logging
import os
import time
import traceback
from collections.abc import Callable, Iterable
from concurrent.futures import Executor, ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from dempoly import outdir
from dempoly.errors import DempolyError, InvalidParameterError, OutputFolderError, ProtocolMismatchError
from dempoly.formats.io import SCHEMA_VERSION, read_json, write_json
from dempoly.heaps.checkpoint import CHECKPOINT_EVERY_S, Checkpoint
from dempoly.heaps.lattice import h1
from dempoly.heaps.params import HeapParams
from dempoly.heaps.pouring import h2, h3
from dempoly.heaps.result import Heap, HeapDrawer, save

__all__ = [
    "BUILDERS",
    "build",
    "build_many",
    "ensemble_params",
    "members",
    "found_outcomes",
    "examine",
    "refuse_other",
    "run_job",
    "run_jobs",
    "JobOutcome",
    "process_pool",
    "dask_available",
]

BUILDERS = {"h1": h1, "h2": h2, "h3": h3}


def build(kind: str | HeapParams, **options) -> Heap:
    """Build heap ``kind`` ("h1", "h2", "h3") with `HeapParams` fields and builder options as keywords,
    or the heap a `HeapParams` describes."""
    if isinstance(kind, HeapParams):
        return BUILDERS[kind.kind](kind, **options)
    if kind not in BUILDERS:
        raise InvalidParameterError(f"heap kind must be one of {sorted(BUILDERS)}, got {kind!r}")
    return BUILDERS[kind](**options)


def _build_job(job: tuple[str, dict]) -> Heap:
    kind, parameters = job
    return build(kind, **parameters)


def build_many(
    kind: str, seeds: Iterable[int], executor: Executor | None = None, max_workers: int = 2, **parameters
) -> list[Heap]:
    """Build one heap per seed, in parallel through a `concurrent.futures` executor.

    Parameters
    ----------
    kind : ``"h1"``, ``"h2"`` or ``"h3"``.
    seeds : iterable of int.
    executor : Executor, optional
        Any executor (a ThreadPoolExecutor, a serial one in tests, …). Default: a `process_pool` of
        ``max_workers`` processes (2: the machine's cores), closed afterwards.
    parameters : `HeapParams` fields and builder options (``progress`` is switched off).

    Returns the heaps in the order of ``seeds``.
    """
    jobs = [(kind, {**parameters, "seed": int(s), "progress": False}) for s in seeds]
    if executor is not None:
        return list(executor.map(_build_job, jobs))
    with process_pool(max_workers) as pool:
        return list(pool.map(_build_job, jobs))


def process_pool(max_workers: int) -> ProcessPoolExecutor:
    """A process pool whose workers start from a fresh interpreter (the "forkserver" start method).

    A worker forked from a process that has run the compiled engine's parallel kernels would be killed
    by GNU OpenMP ("fork() called from a process already using GNU OpenMP"); a fresh one loads the
    compiled kernels from numba's disk cache in well under a second.
    """
    import multiprocessing

    if int(max_workers) != max_workers or max_workers < 1:
        raise InvalidParameterError(f"workers must be a whole number >= 1, got {max_workers!r}")
    return ProcessPoolExecutor(max_workers=max_workers, mp_context=multiprocessing.get_context("forkserver"))


def _print_line(line: str) -> None:
    print(line, flush=True)  # at once, also into a file (a run under nohup)


def dask_available() -> bool:
    """Whether dask.distributed imports (the ``dask`` extra: ``pip install dempoly[dask]``)."""
    try:
        import dask.distributed  # noqa: F401
    except ImportError:
        return False
    return True


def ensemble_params(kind: str, seeds: int, seed: int = 0, **fields) -> list[HeapParams]:
    """``seeds`` heaps of ``kind``: streams 0 … seeds−1 of ``SeedSequence(seed)`` (`members`)."""
    return members(HeapParams(kind=kind, seed=seed, **fields), seeds)


def members(params: HeapParams, seeds: int) -> list[HeapParams]:
    """The ensemble of ``seeds`` heaps like ``params``: streams 0 … seeds−1 of its seed (h1 without
    jitter or disorder is not random: one heap)."""
    if int(seeds) != seeds or seeds < 1:
        raise InvalidParameterError(f"seeds must be a whole number >= 1, got {seeds!r}")
    if params.kind == "h1" and not params.jitter and not params.disorder:
        return [params.replace(stream=None)]
    return [params.replace(stream=k) for k in range(int(seeds))]


@dataclass
class JobOutcome:
    """What became of one job: its parameters, folder, and summary or error."""

    params: HeapParams
    folder: Path
    summary: dict | None = None
    error: str | None = None

    @property
    def ok(self) -> bool:
        return self.error is None


def run_job(
    params: HeapParams,
    folder: str,
    draw: HeapDrawer | None = None,
    checkpoint_every: float = CHECKPOINT_EVERY_S,
    resume: bool = False,
    threads: int | None = 1,
) -> dict:
    """Build one heap with checkpoints in ``folder/.checkpoint`` and write it to ``folder``; its summary.

    What a worker runs (a module-level function, so that process pools and dask can send it). Its
    progress is a line on its stderr at a steady interval (`dempoly.progress`), naming the heap: on
    one machine the workers share the command's stderr, so a log shows every heap moving. ``draw`` draws
    the heap's figures into its folder (`dempoly.heaps.save`); a module-level function, so that it is
    sent to the worker by name (`dempoly.figures.heap_plots.draw_heap_figures`).
    """
    folder = Path(folder)
    checkpoint = Checkpoint(folder / ".checkpoint", params, every_s=checkpoint_every)
    if resume:
        checkpoint.discard_if_damaged(report=_print_line)
    heap = build(params, progress="lines", threads=threads, checkpoint=checkpoint, resume=resume)
    save(heap, folder, draw=draw)
    checkpoint.remove()
    return heap.summary()


def run_jobs(
    jobs: list[HeapParams],
    out: str | Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    draw: HeapDrawer | None = None,
    checkpoint_every: float = CHECKPOINT_EVERY_S,
    resume: bool = False,
    report: Callable[[str], object] | None = _print_line,
    use_dask: bool | None = None,
) -> list[JobOutcome]:
    """Run ``jobs``, each into ``out/<label>``; return their outcomes in the order of ``jobs``.

    Parameters
    ----------
    scheduler : str, optional
        Address of a running dask scheduler (default: ``DASK_SCHEDULER_ADDRESS``, else a
        `LocalCluster` of ``workers`` processes).
    workers : int, optional
        Local worker processes (default: one per core).
    use_dask : bool, optional
        None: dask if it imports, else a local process pool; False: the process pool.
    report : callable
        Called with a line per finished job (default: printed at once).
    draw : HeapDrawer, optional
        Draws each heap's figures into its folder (`run_job`); None: no figures.

    Ctrl-C (KeyboardInterrupt) cancels the queued jobs and stops the workers at once; what finished
    is kept. A job that fails is reported with its parameters; the others go on.
    """
    out = Path(out)
    workers = (os.cpu_count() or 1) if workers is None else workers
    if int(workers) != workers or workers < 1:
        raise InvalidParameterError(f"workers must be a whole number >= 1, got {workers!r}")
    scheduler = scheduler or os.environ.get("DASK_SCHEDULER_ADDRESS") or None
    if use_dask is None:
        use_dask = dask_available()
    if scheduler and not use_dask:
        raise InvalidParameterError(
            f"--scheduler {scheduler} needs dask.distributed: pip install 'dempoly[dask]'"
        )
    outcomes = [JobOutcome(p, out / p.label) for p in jobs]
    todo = list(range(len(jobs)))
    if resume:
        check_one_protocol(jobs, out)  # a folder of another protocol is refused before any work
    if resume:  # a job whose folder holds its finished, verified heap is not run again
        examined = [refuse_other(outcomes[k].folder, jobs[k]) for k in todo]  # all refused before any work
        for k, (status, summary, reason) in zip(list(todo), examined, strict=True):
            outcomes[k].summary = summary
            if status == "finished":
                todo.remove(k)
                # a checkpoint left by a build stopped between its save and its removal
                Checkpoint(outcomes[k].folder / ".checkpoint", jobs[k]).remove()
            elif status == "damaged" and report is not None:
                report(f"{outcomes[k].folder}: {reason}: it is built again")
    args = [(jobs[k], str(outcomes[k].folder), draw, checkpoint_every, resume) for k in todo]
    start = time.perf_counter()
    done = len(jobs) - len(todo)

    def finished(k: int, summary: dict | None, error: str | None) -> None:
        nonlocal done
        done += 1
        o = outcomes[k]
        o.summary, o.error = summary, error
        record_failure(out, o.params, error)
        if report is None:
            return
        if error is None:
            line = (
                f"{summary['n_particles']} particles, slope {summary['angle_of_repose_deg']:.1f}°, "
                f"{summary['wall_time_s']:.0f} s, relaxation "
                f"{'reached' if summary['relaxation_criterion_reached'] else 'NOT reached'} -> {o.folder}"
            )
        else:
            line = f"FAILED ({error.strip().splitlines()[-1]}); parameters {o.params.to_dict()}"
        report(f"[{done}/{len(jobs)}, {time.perf_counter() - start:.0f} s] {o.params.label}: {line}")

    def finished_job(i: int, summary: dict | None, error: str | None) -> None:
        finished(todo[i], summary, error)

    with outdir.lock(out):  # re-entrant: `dempoly heap` holds it already
        if args and use_dask:
            _run_dask(args, finished_job, scheduler, workers)
        elif args:
            _run_pool(args, finished_job, workers)
    return outcomes


# A heap that failed (a `SimulationBlowUp`, …) leaves no folder; what became of it is kept in the ensemble's
# folder, so that a page written later from the records (`recorded_outcomes`, ``--page-only``) counts it as
# failed, with its error, and not as "not built". A later success of the same job takes it out.
FAILURES_NAME = "failures.json"


def record_failure(out: str | Path, params: HeapParams, error: str | None) -> None:
    """Keep (``error`` a traceback or message) or drop (None) ``params``' entry in ``out/failures.json``:
    its label, parameters and the error's last line."""
    failures = recorded_failures(out)
    if error is not None:
        failures[params.label] = {"parameters": params.to_dict(), "error": error.strip().splitlines()[-1]}
    elif failures.pop(params.label, None) is None:
        return  # a success with nothing recorded: the common case writes nothing
    Path(out).mkdir(parents=True, exist_ok=True)
    write_json(Path(out) / FAILURES_NAME, {"failures": failures}, kind="heap-failures")


def recorded_failures(out: str | Path) -> dict[str, dict]:
    """``out/failures.json``'s entries by label (empty without the file)."""
    path = Path(out) / FAILURES_NAME
    return read_json(path, kind="heap-failures")["failures"] if path.exists() else {}


# The files of a heap's folder whose presence without a manifest means an unfinished or foreign result.
RESULT_FILES = ("summary.json", "profiles.json", "state.npz")


def check_one_protocol(jobs: list[HeapParams], out: str | Path) -> None:
    """Refuse to resume into ``out`` if a heap finished there was built by a protocol none of ``jobs``
    has (`HeapParams.protocol_key`: kind, grains, disorder, protocol, impact speed).

    Raises
    ------
    ProtocolMismatchError
        Naming the heap's folder, its protocol and the protocols asked for.
    """
    import json

    asked = []
    for p in jobs:
        if p.protocol_key not in asked:
            asked.append(p.protocol_key)
    for path in sorted(Path(out).glob("*/summary.json")):
        try:
            found = HeapParams.from_dict(json.loads(path.read_text())["parameters"]).protocol_key
        except (ValueError, KeyError, TypeError, InvalidParameterError):
            continue  # not a heap's summary: finished_summary ignores it as well
        if found not in asked:
            raise ProtocolMismatchError(
                f"--resume into {out}: {path.parent.name} was built as {found}, but this run builds "
                f"{asked}; resuming would mix two protocols in one "
                "folder. Give another --out, or resume with the parameters that folder was built with"
            )


def examine(folder: str | Path, params: HeapParams) -> tuple[str, dict | None, str]:
    """What a heap's folder holds for a job of ``params``: ``(status, summary, reason)``.

    ``status`` is ``"finished"`` (its manifest verifies and its summary is of ``params``: the summary is
    returned), ``"empty"``, ``"damaged"`` (a file missing, truncated or edited, or no manifest: the
    reason names the file) or ``"other"`` (a finished heap of other parameters: the reason names them).
    """
    folder = Path(folder)
    verdict = outdir.verify(folder, result_files=RESULT_FILES)
    if verdict.status != "finished":
        return verdict.status, None, verdict.reason
    try:
        summary = read_json(folder / "summary.json", required=("parameters",))
        theirs = HeapParams.from_dict(summary["parameters"])
    except (DempolyError, TypeError, ValueError) as e:
        return "damaged", None, f"summary.json: {e}"
    if summary.get("schema_version") != SCHEMA_VERSION:
        wrote = summary.get("dempoly_version", "an unknown version")
        found = summary.get("schema_version")
        return "other", None, (f"it holds a heap written by dempoly {wrote} with schema version {found!r}; "
                               f"this dempoly writes {SCHEMA_VERSION}")  # fmt: skip
    if theirs != params:
        ours, there = params.to_dict(), theirs.to_dict()
        differ = ", ".join(f"{k}: {there[k]!r} there, {ours[k]!r} asked" for k in ours if ours[k] != there[k])
        return "other", None, f"it holds a finished heap of other parameters ({differ})"
    return "finished", summary, ""


def finished_summary(outcome: JobOutcome) -> dict | None:
    """The summary in a job's folder if it holds the verified, finished heap of the job's parameters."""
    status, summary, _ = examine(outcome.folder, outcome.params)
    return summary if status == "finished" else None


def refuse_other(folder: str | Path, params: HeapParams) -> tuple[str, dict | None, str]:
    """`examine`, raising `OutputFolderError` for a finished heap of other parameters: ``--resume``
    never replaces one."""
    status, summary, reason = examine(folder, params)
    if status == "other":
        raise OutputFolderError(
            f"{folder}: {reason}. --resume continues a build of the same parameters and never replaces a "
            "finished one: give another --out, or run without --resume to build it anew"
        )
    return status, summary, reason


def _run_pool(args: list[tuple], finished, workers: int) -> None:
    from concurrent.futures import as_completed

    pool = process_pool(min(workers, len(args)) or 1)
    futures = {pool.submit(run_job, *a): k for k, a in enumerate(args)}
    try:
        for future in as_completed(futures):
            try:
                finished(futures[future], future.result(), None)
            except Exception:
                finished(futures[future], None, traceback.format_exc())
    except KeyboardInterrupt:
        # stop at once: cancel what is queued and end the workers (their checkpoints stay for --resume)
        # the worker list is taken first: shutdown may already have set pool._processes to None
        processes = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            process.terminate()
        raise
    pool.shutdown()


def _stop_local_workers() -> None:
    """End this process's worker processes at once (a LocalCluster's nannies wait for running tasks;
    a heap build runs for many minutes). Their checkpoints stay for --resume."""
    import multiprocessing

    for child in multiprocessing.active_children():
        child.kill()


def _run_dask(args: list[tuple], finished, scheduler: str | None, workers: int) -> None:
    from dask.distributed import Client, LocalCluster

    cluster = None
    if scheduler:
        client = Client(scheduler)
    else:
        cluster = LocalCluster(
            n_workers=min(workers, len(args)) or 1, threads_per_worker=1, processes=True,
            dashboard_address=":0",
        )  # fmt: skip
        client = Client(cluster)
    interrupted = False
    futures: list = []
    try:
        futures = [
            client.submit(run_job, *a, key=f"dempoly-heap-{a[0].label}-{k}", pure=False)
            for k, a in enumerate(args)
        ]
        # poll rather than block in dask's as_completed: a Ctrl-C must reach this thread at once, and a
        # sleep is where Python delivers it (a wait inside dask's machinery was seen to swallow it)
        pending = set(range(len(futures)))
        while pending:
            ready = sorted(k for k in pending if futures[k].done())
            if not ready:
                time.sleep(0.2)
                continue
            for k in ready:
                pending.discard(k)
                try:
                    finished(k, futures[k].result(), None)
                except Exception:
                    finished(k, None, traceback.format_exc())
    except KeyboardInterrupt:
        interrupted = True
        # the nannies log each worker we end ("Restarting worker"): noise after a Ctrl-C
        logging.getLogger("distributed").setLevel(logging.CRITICAL)
        with contextlib.suppress(Exception):
            client.cancel(futures, force=True)
        if cluster is not None:
            _stop_local_workers()
        raise
    finally:
        if not interrupted:
            # the nannies warn that a worker "still alive after 4.0 seconds" is killed at the close of a
            # finished run (its numba threads end slowly on a loaded machine): nothing is lost, noise
            for name in ("distributed", "distributed.nanny"):
                logging.getLogger(name).setLevel(logging.ERROR)
            client.close(timeout=30)
            if cluster is not None:
                cluster.close(timeout=30)
        else:  # the workers are gone: a close that times out must not hide the interrupt
            with contextlib.suppress(Exception):
                client.close(timeout=2)
            if cluster is not None:
                with contextlib.suppress(Exception):
                    cluster.close(timeout=2)


def found_outcomes(jobs: list[HeapParams], out: str | Path) -> list[JobOutcome]:
    """The outcomes of ``jobs`` as their folders in ``out`` hold them, building nothing: a job whose
    folder holds its finished heap has its summary, the others the error "not built"."""
    outcomes = [JobOutcome(p, Path(out) / p.label) for p in jobs]
    for o in outcomes:
        status, o.summary, reason = examine(o.folder, o.params)
        o.error = None if status == "finished" else ("not built" if status == "empty" else reason)
    return outcomes
