"""What dempoly's tests (tests/) and its validation (validation/) share, importable as any module is.

Like `numpy.testing`, a part of the package for checking it, which the core never imports. Each module
imports only what it needs (hypothesis only in `strategies`, which the ``test`` extra installs):

- `scenes`: `agitated_scene` (12-gons thrown about in a box) and `moving_wall_scene` (the same with a
  sliding floor and a turning paddle);
- `polygons`: random convex polygons and pairs from a numpy seed, padded arrays for `overlap_batch`;
- `strategies`: hypothesis strategies for convex polygons and pairs, near-degenerate ones included;
- `exact`: the exact overlap (rational arithmetic, nothing rounded) and the rounding bounds of a clipper;
- `report`: the validation report, each case with setup, theory, measurement, tolerance and verdict;
- `vtu`: a reader of the VTK XML files `dempoly.formats.vtk` writes, from the format's specification
  (not meshio).

Import the module you need (``from dempoly.testing.scenes import agitated_scene``): this package's own
import loads none of them.
"""
