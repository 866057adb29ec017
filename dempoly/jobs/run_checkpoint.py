"""Checkpoints of ``dempoly run``: a run of a scene file that is interrupted continues bit-identically.

A checkpoint lives in ``OUT/.checkpoint`` and is three files, each written atomically (`dempoly.formats.io`):
``state-<step>.npz`` (the `Simulation`, `Simulation.save`), ``frames-<step>.npz`` (the film's frames
recorded so far, `dempoly.formats.frames.FrameRecorder.save`) and ``checkpoint.json``, written last: the
scene's identity (a SHA-256 of the scene file after ``--set``), the measure series so far, the pours'
counts and random generator, the positions at t = 0, the VTK frames written so far, and the SHA-256 of the two
``.npz`` files with a digest of it all. A checkpoint is taken only right after the run's observers
have all been called at a step (a snapshot), where nothing is pending, so that a run resumed from it
calls the same observers at the same steps with the same inputs as the uninterrupted one: its final
``state.npz`` and ``frames.npz`` are the same bytes.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from dempoly.errors import InvalidParameterError, StateFileError
from dempoly.formats.checkpoint import CHECKPOINT_EVERY_S, CheckpointFolder, checkpoint_problem
from dempoly.formats.io import content_digest, read_json, write_json
from dempoly.outdir import sha256

__all__ = ["RunCheckpoint", "scene_identity", "CHECKPOINT_EVERY_S"]

FORMAT = "dempoly-run-checkpoint"


def scene_identity(raw: dict) -> str:
    """SHA-256 of a scene file's content after overrides (what a checkpoint or result is of)."""
    return hashlib.sha256(json.dumps(raw, sort_keys=True, default=str).encode("utf-8")).hexdigest()


class RunCheckpoint(CheckpointFolder):
    """The checkpoint folder of one ``dempoly run``.

    Parameters
    ----------
    folder : where the files go (created at the first save).
    identity : `scene_identity` of the scene being run: a checkpoint of another scene is refused.
    every_s : wall-clock seconds between checkpoints (0: at every snapshot, for tests).
    """

    def __init__(self, folder: str | Path, identity: str, every_s: float = CHECKPOINT_EVERY_S) -> None:
        super().__init__(folder, every_s, option="--checkpoint-every")
        self.identity = identity
        self.step: int | None = None  # of the last checkpoint saved or loaded

    def save(self, sim, recorder, extra: dict) -> None:
        """Write the simulation, the recorded frames and the run's ``extra`` state (JSON values)."""
        self.folder.mkdir(parents=True, exist_ok=True)
        step = int(sim.state.step)
        old = [p for p in self.folder.glob("*.npz")]
        state = sim.save(self.folder / f"state-{step:012d}.npz")
        frames = recorder.save(self.folder / f"frames-{step:012d}.npz")
        body = {
            "identity": self.identity,
            "step": step,
            "state": state.name,
            "state_sha256": sha256(state),
            "frames": frames.name,
            "frames_sha256": sha256(frames),
            "extra": extra,
        }
        write_json(self.index, {**body, "digest": content_digest(body)}, kind=FORMAT)
        for path in old:
            if path not in (state, frames):
                path.unlink(missing_ok=True)
        self._count_save()
        self.step = step

    def problem(self) -> str | None:
        """What is wrong with the checkpoint (unreadable, edited, a file missing or changed), or None."""
        return checkpoint_problem(self.index, ("identity", "step", "extra"), ("state", "frames"), kind=FORMAT)

    def load(self, engine: str | None = None):
        """The checkpointed simulation, frames and extra state: ``(sim, frames, extra)``.

        Raises
        ------
        StateFileError
            The checkpoint is damaged (`problem`).
        InvalidParameterError
            It is of another scene (other file content or other ``--set`` values).
        """
        from dempoly.formats.frames import load_frames
        from dempoly.simulation import Simulation

        problem = self.problem()
        if problem is not None:
            raise StateFileError(self.index, f"the checkpoint is damaged: {problem}")
        data = read_json(self.index, kind=FORMAT)
        if data["identity"] != self.identity:
            raise InvalidParameterError(
                f"the checkpoint in {self.folder} is of another scene (the file or its --set values differ): "
                "resume with the same scene file and --set values, or run without --resume"
            )
        sim = Simulation.load(self.folder / data["state"], engine=engine)
        frames = load_frames(self.folder / data["frames"])
        self.step = int(data["step"])
        return sim, frames, data["extra"]


def rng_state(rng: np.random.Generator) -> dict:
    """A generator's state as JSON values (`restore_rng` sets it back exactly)."""
    return rng.bit_generator.state


def restore_rng(rng: np.random.Generator, state: dict) -> None:
    rng.bit_generator.state = state
