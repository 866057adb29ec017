"""Checkpoints of a heap build: a long build that is killed continues from its last checkpoint.

A checkpoint is a pair of files in the build's checkpoint folder: ``state-<step>.npz`` (the
`Simulation`, `Simulation.save`) and ``checkpoint.json`` (the build's parameters, its phase and the
loop variables of that phase, the generator's state, and the name and SHA-256 of the state file, with
a digest of it all, so that a damaged or edited checkpoint is found, `problem`). Each is written
to a temporary file and moved into place with `os.replace`, the state first: whenever the process
dies, ``checkpoint.json`` names a complete state file. The builders save only at points of their loops
where nothing is pending (between runs of steps, after the integrator has started any new body), so a
build resumed from a checkpoint goes on exactly as the uninterrupted one would: bit-identical.
"""

from __future__ import annotations

from pathlib import Path

from dempoly.errors import DempolyError, InvalidParameterError, StateFileError
from dempoly.formats.checkpoint import CHECKPOINT_EVERY_S, CheckpointFolder, checkpoint_problem
from dempoly.formats.io import content_digest, read_json
from dempoly.heaps.output import jsonable, write_json
from dempoly.heaps.params import HeapParams
from dempoly.outdir import sha256
from dempoly.simulation import Simulation

__all__ = ["Checkpoint", "CHECKPOINT_EVERY_S"]

# What `Checkpoint.load` needs from checkpoint.json.
INDEX_KEYS = ("params", "phase", "state", "progress")


class Checkpoint(CheckpointFolder):
    """A build's checkpoint folder.

    Parameters
    ----------
    folder : path
        Where the checkpoint files go (created if needed).
    params : HeapParams
        The build's parameters: a checkpoint of other parameters is refused on `load`.
    every_s : float
        Wall-clock seconds between checkpoints (`due`); 0 saves at every opportunity (tests).
    """

    def __init__(self, folder: str | Path, params: HeapParams, every_s: float = CHECKPOINT_EVERY_S) -> None:
        super().__init__(folder, every_s)
        self.params = params

    def save(self, sim: Simulation, phase: str, progress: dict) -> Path:
        """Write the simulation and the build's ``progress`` in ``phase``; returns the index file."""
        self.folder.mkdir(parents=True, exist_ok=True)
        state = sim.save(self.folder / f"state-{sim.state.step:012d}.npz")  # atomic (dempoly.formats.io)
        old = self._state_file()
        body = {"params": self.params.to_dict(), "phase": phase, "state": state.name, "step": sim.state.step,
                "progress": jsonable(progress), "state_sha256": sha256(state)}  # fmt: skip
        write_json(self.index, {**body, "digest": content_digest(body)})
        if old is not None and old != state:
            old.unlink(missing_ok=True)
        self._count_save()
        return self.index

    def _state_file(self) -> Path | None:
        if not self.exists():
            return None
        try:
            name = read_json(self.index, required=INDEX_KEYS)["state"]
        except StateFileError:
            return None
        return self.folder / name if isinstance(name, str) and Path(name).name == name else None

    def problem(self) -> str | None:
        """What is wrong with the checkpoint here, or None if it is whole: an unreadable or edited
        ``checkpoint.json`` (its digest no longer matches its content) or a state file that is missing
        or not the one it names (truncated, replaced); `dempoly.formats.checkpoint.checkpoint_problem`."""
        return checkpoint_problem(self.index, INDEX_KEYS, ("state",))

    def load(self, engine: str | None = None) -> tuple[Simulation, str, dict]:
        """The checkpointed simulation, phase and progress.

        Raises
        ------
        InvalidParameterError
            There is no checkpoint here, or it is of a build with other parameters (named).
        """
        if not self.exists():
            raise InvalidParameterError(f"no checkpoint in {self.folder} to resume from")
        problem = self.problem()
        if problem is not None:
            raise StateFileError(
                self.index, f"the checkpoint is damaged: {problem}; remove {self.folder} to build afresh"
            )
        data = read_json(self.index, required=INDEX_KEYS)
        try:
            saved = HeapParams.from_dict(data["params"])
        except (DempolyError, TypeError, ValueError) as e:
            raise StateFileError(self.index, f"its parameters are invalid: {e}") from e
        if saved != self.params:
            ours, theirs = self.params.to_dict(), saved.to_dict()
            differ = {k: (theirs[k], ours[k]) for k in ours if ours[k] != theirs[k]}
            raise InvalidParameterError(
                f"the checkpoint in {self.folder} is of a build with other parameters "
                f"(field: (checkpoint, asked)): {differ}; resume with the same parameters or remove it"
            )
        # the build's skin, whatever the checkpoint's simulation used: it changes no bit (HeapParams.skin)
        sim = Simulation.load(self.folder / data["state"], engine=engine, skin=self.params.skin)
        return sim, data["phase"], data["progress"]

    def discard_if_damaged(self, report=None) -> str | None:
        """Remove a damaged checkpoint (`problem`), saying so through ``report``; returns the problem.

        A checkpoint only saves time: a damaged one is dropped and the build starts again, rather than
        refusing a resume that can only fail."""
        if not self.exists():
            return None
        problem = self.problem()
        if problem is not None:
            if report is not None:
                report(f"the checkpoint in {self.folder} is damaged ({problem}): it is removed and the build "
                       "starts again")  # fmt: skip
            self.remove()  # every state and temporary file too, named by the index or not
        return problem
