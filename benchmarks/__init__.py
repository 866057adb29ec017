"""dempoly's benchmarks: ``python -m benchmarks`` (``--quick`` for a ~2 minute run, ``--help`` for more).

Not part of the test run: speed is measured here and never asserted. Each run writes
``benchmarks/results/<machine>.json`` (every repeat, medians, the spread, the machine, the versions),
``<machine>.md`` (the tables) and ``<machine>-*.png`` (the figures). The sections:

- ``overlap``: cost per 12-gon pair of the reference `overlap`, `overlap_batch` (numpy), the compiled
  kernel and shapely's vectorized intersection, on shallow contacts like a heap's;
- ``scaling``: step time and cost per body-step against N (10² … 10⁴ bodies) for each engine, for a
  dense packing at rest and a falling stream;
- ``h1``: one step of the paper-scale h1 lattice (rows 100, 97, …, 1; bottom row fixed) per engine,
  against pymunk's step on the same polygons and positions (its default 10 iterations), in the same run;
- ``profile``: where one h1 step's time goes for each engine (broad phase, overlap, forces, integration);
- ``end_to_end`` (only with ``--end-to-end``): building h1, h2, h3 with `dempoly.heaps` — wall time,
  steps, steps per second.

Two studies run on their own: ``python -m benchmarks.heaps`` (cost of each heap, stresses when dt is
halved) and ``python -m benchmarks.heap_dt --out STEM`` (the heap time step from base-stress error
against cost: h1 and h2 at base 30, dt = t_c/10 … t_c/100; issue 9).

Times are wall-clock medians over repeats; the CPU time of the process is recorded beside them, and
their ratio shows how much other work shared the machine. Ratios are taken repeat by repeat within one
run, then their median.
"""
