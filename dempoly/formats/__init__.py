"""File formats: everything dempoly writes and reads back, each versioned (docs/design.md §8).

Every file carries a format name and version, is written atomically (a temporary file moved into
place) and is read back with one named error, `StateFileError`, when it cannot be. This package imports
nothing on its own: import the module you need.

- `dempoly.formats.io` — versioned ``.npz`` and JSON files, atomic writers, readers and the version
  checks (`read_npz`, `read_json`, `check_schema_version`, `check_text_version`).
- `dempoly.formats.statefile` — the state file of a `Simulation` (`Simulation.save`, `Simulation.load`).
- `dempoly.formats.vtk` — ParaView series of a run (`VTKWriter`, `read_series`, `read_frame`).
- `dempoly.formats.scenefile` — scene files: TOML parsed, checked and built into a `SceneSpec`
  (`load_scene_file`); running one is an application, `dempoly.jobs.scene_run`, whose checkpoints
  (`dempoly.jobs.run_checkpoint`) are the run's own state.

The old paths `dempoly.io`, `dempoly.vtk`, `dempoly.scenefile` and `dempoly.simulation.statefile`
re-export these modules, so that code written against them keeps working.
"""
