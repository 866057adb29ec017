"""What every heap builder does around its physics: parameters, the simulation, progress, checkpoints.

A builder (`dempoly.heaps.h1`, `h2`, `h3`) is a pure function of its `HeapParams`; `Build` holds what
is not physics — the progress bar, the compiled engine's threads, the checkpoint and whether the build
resumes from it — and the record of the build (construction, wall time).
"""

from __future__ import annotations

import time
from collections.abc import Callable

from dempoly.errors import InvalidParameterError
from dempoly.heaps.checkpoint import Checkpoint
from dempoly.heaps.params import HeapParams, default_engine
from dempoly.heaps.relaxation import Progress, relax
from dempoly.heaps.result import Heap
from dempoly.scene import Scene
from dempoly.simulation import Simulation

__all__ = ["Build", "OPTIONS"]

OPTIONS = ("progress", "threads", "checkpoint", "resume", "observers")


def compile_first(engine: str | None) -> None:
    """Compile (or load) the compiled engine before the clock starts: its one-off cost is reported as
    ``compile_time_s``, apart from the build's ``wall_time_s``."""
    if (engine or default_engine()) == "compiled":
        from dempoly.engines.compiled import ensure_compiled

        ensure_compiled()


class Build:
    """A heap build under way (see the module docstring); made by `start`."""

    def __init__(
        self,
        params: HeapParams,
        progress: bool | str | None = False,
        threads: int | None = None,
        checkpoint: Checkpoint | None = None,
        resume: bool = False,
        observers: list | None = None,
    ) -> None:
        self.params = params
        self.observers = list(observers or [])  # (callable, every): e.g. a dempoly.formats.vtk.VTKWriter
        self.show_progress = progress
        self.threads = threads
        self.checkpoint = checkpoint
        self.construction: dict = {}
        self._clock = time.perf_counter()
        self._before = 0.0
        self.resumed: tuple[Simulation, str, dict] | None = None
        if resume:
            if checkpoint is None:
                raise InvalidParameterError("resume=True needs a checkpoint (a dempoly.heaps.Checkpoint)")
            if checkpoint.exists():
                sim, phase, progress_saved = checkpoint.load(engine=params.engine or default_engine())
                self._observe(sim)
                self.construction = progress_saved.pop("construction", {})
                self._before = progress_saved.pop("wall_time_s", 0.0)
                self.resumed = (sim, phase, progress_saved)

    @classmethod
    def start(cls, kind: str, params: HeapParams | None, options: dict) -> Build:
        """Split ``options`` into `HeapParams` fields and build options, check them, compile first."""
        extra = {k: options.pop(k) for k in OPTIONS if k in options}
        if params is None:
            params = HeapParams.from_dict({"kind": kind, **options})  # an unknown name is named
        elif not isinstance(params, HeapParams):
            raise InvalidParameterError(f"params must be a HeapParams, got {type(params).__name__}")
        else:
            params = params.replace(kind=kind, **options)
        compile_first(params.engine)
        return cls(params, **extra)

    @property
    def wall_time_s(self) -> float:
        """Wall-clock seconds of the build so far (its runs before a resume included)."""
        return self._before + time.perf_counter() - self._clock

    def simulation(self, scene: Scene) -> Simulation:
        p = self.params
        sim = Simulation(
            scene,
            p.time_step(),
            integrator=p.integrator,
            engine=p.engine or default_engine(),
            threads=self.threads,
            skin=p.skin,
        )
        return self._observe(sim)

    def _observe(self, sim: Simulation) -> Simulation:
        """Add the build's observers (a resumed simulation gets them too)."""
        for fn, every in self.observers:
            sim.add_observer(fn, every)
        return sim

    def progress(self, total: int, dt: float | None = None) -> Progress:
        # an ensemble's worker ("lines") names its heap in full: several print into one log
        p = self.params
        label = p.label if self.show_progress == "lines" else f"{p.kind} base {p.base}"
        return Progress(self.show_progress, total, label, dt)

    def checkpoint_due(self, sim: Simulation, phase: str, progress: Callable[[], dict]) -> None:
        """Save a checkpoint if one is due (nothing without a checkpoint); ``progress()`` gives the
        phase's own state, asked only then (the pour's holds the generator's state, costly to copy at
        every return of a run)."""
        if self.checkpoint is not None and self.checkpoint.due():
            state = {**progress(), "construction": self.construction, "wall_time_s": self.wall_time_s}
            self.checkpoint.save(sim, phase, state)

    def relax(self, sim: Simulation, movable, rows: float, bar: Progress, resumed: dict, keep: dict) -> dict:
        """`relax` the heap with the build's settings, from where a resumed build left off (``resumed``:
        the progress of a checkpoint in the relax phase, else empty); each checkpoint keeps ``keep``."""
        p = self.params
        return relax(
            sim,
            movable,
            rows=rows,
            relax_energy=p.relax_energy,
            max_relax_time=p.relax_time_cap(),
            relaxer=p.relaxer,
            bar=bar,
            start_time=resumed.get("relax_start"),
            fire_state=resumed.get("fire"),
            on_window=lambda state: self.checkpoint_due(sim, "relax", lambda: {**state, **keep}),
        )

    def finish(self, sim: Simulation, floor_level: float, relaxation: dict) -> Heap:
        return Heap(
            kind=self.params.kind,
            sim=sim,
            params=self.params,
            floor_level=floor_level,
            relaxation=relaxation,
            construction=self.construction,
            wall_time_s=self.wall_time_s,
        )
