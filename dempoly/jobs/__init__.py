"""Jobs: applications that run a simulation into an output folder and write everything it makes.

- `dempoly.jobs.scene_run` — a scene file run (``dempoly run``): `run_scene` steps a checked
  `dempoly.formats.scenefile.SceneSpec`, with checkpoints and ``--resume``, and writes its summary,
  state, frames, VTK series, film and figures.
- `dempoly.jobs.run_checkpoint` — its checkpoints (`RunCheckpoint`): the simulation, the frames so far
  and the run's own state (measure series, pours, random generator), from which a run resumes
  bit-identically. The old path `dempoly.run_checkpoint` re-exports it.

A job sits above the core and the file formats (docs/design.md §8) and draws through the drawing wing
(`dempoly.figures`); it never imports the command line, which calls it. This package imports nothing on
its own: import the module you need.
"""
