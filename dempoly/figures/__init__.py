"""The drawing wing: figures and films, drawn from data that the core computes (docs/design.md §8).

Nothing in the core (layers 1–4 of docs/design.md §8) imports this package, as pymunk's drawing adapters
import pymunk and never the reverse (`tests/test_layout.py` checks it). Every module here reads a
`Simulation`, a heap or recorded frames and never changes them; matplotlib is imported only here.

- `dempoly.figures.plot` — a packing drawn as polygons with the contact forces as a force network
  (`draw_packing`).
- `dempoly.figures.heap_plots` — the paper's heap figures: Fig. 2 (the heaps drawn), Fig. 3 (stress along
  the base) and the time-step study's error against cost. The computations they draw live in the library
  (`dempoly.stress.average_profiles`, `dempoly.heaps`). The heaps never draw: the command line hands
  `draw_heap_figures` to `dempoly.heaps.save` and `draw_paper_figures` to `dempoly.heaps.paper.write`.
- `dempoly.figures.runs` — the figures of a scene-file run (`draw_run_figures`: ``final.png``,
  ``measures.png``).
- `dempoly.figures.studies` — the figures of the studies of what builds a dip (`dempoly.heaps.studies`).
- `dempoly.figures.studies_e` — the figure of study e, h1 and μ (`dempoly.heaps.studies.mu_path_page`).
- `dempoly.figures.film` — films of a run: `FrameRecorder` (an observer), `load_frames`, `render_film`
  (mp4, GIF).

The old paths `dempoly.plot`, `dempoly.heap_plots` and `dempoly.film` re-export these modules, so that
scripts written against them keep working.
"""
