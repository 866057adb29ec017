"""The command-line wing: the ``dempoly`` command, in one package (docs/design.md §8).

Nothing in the core (layers 1–4 of docs/design.md §8) imports this package (`tests/test_layout.py` checks
it); the commands call the library and print what it returns.

- `dempoly.cli.commands` — ``main`` (the commands; ``console`` runs it as the console entry point
  ``dempoly`` and ``python -m dempoly``, then exits) and the heap commands: ``dempoly demo``,
  ``heap h1|h2|h3|all``, ``paper``, ``warm-up``, the studies.
- `dempoly.cli.scenes` — the scene-file commands: ``dempoly run``, ``animate``, ``vtk``,
  ``reference check``, ``reference cases``.
- `dempoly.cli.studies` — ``python -m dempoly.heaps.studies``: the studies' heaps run and their pages
  written, with the figures of `dempoly.figures.studies`.
- `dempoly.cli.converters` — the ``argparse`` ``type=`` converters (``--seed``, ``--dt``, ``--scheduler``)
  built on `dempoly.checks`, and `in_cli_words`, the Python API's advice in a command user's words.

The cost models the commands consult before a run stay in the library, beside what they estimate:
`dempoly.heaps.cost` (code that builds heaps asks it too) and `dempoly.run_cost` (the pre-flight's).
The old path `dempoly.cli_scenes` re-exports `dempoly.cli.scenes`.
"""

from dempoly.cli.commands import (
    EXIT_UNRELAXED,
    GRAIN_CHOICES,
    HEAP_DEFAULTS,
    console,
    default_relaxer,
    load_heap,
    main,
    write_heap,
)

__all__ = [
    "main",
    "console",
    "write_heap",
    "load_heap",
    "HEAP_DEFAULTS",
    "EXIT_UNRELAXED",
    "GRAIN_CHOICES",
    "default_relaxer",
]
