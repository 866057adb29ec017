"""The executed solutions on a tutorial's page: each exercise's result as a table (and a figure where the
exercise asks for one), handed to the page's solution dropdowns through MyST-NB's ``glue``.

A tutorial's last cell (tagged ``solutions``; the test suite skips it and checks the solutions directly)
calls ``solutions("06_stacking")``. A solution module defines ``exercise_1()``, ``exercise_2()``, … and,
for an exercise that asks for a plot, ``figure_1(result)``, … that draws it.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def load(name: str):
    """The solution module ``tutorials/solutions/<name>.py``."""
    spec = importlib.util.spec_from_file_location(f"solution_{name}", HERE / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def exercises(module) -> list:
    """The module's ``exercise_k`` functions, in order."""
    found, k = [], 1
    while hasattr(module, f"exercise_{k}"):
        found.append(getattr(module, f"exercise_{k}"))
        k += 1
    return found


def _number(value: float) -> str:
    if value == 0 or not np.isfinite(value):
        return str(value)
    return f"{value:.4g}"


def _value(value) -> str:
    """One cell: numbers to four significant figures, short sequences in full, long ones summarised."""
    if isinstance(value, bool | np.bool_):
        return "yes" if value else "no"
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        return _number(float(value))
    if isinstance(value, str):
        return value.replace("|", "\\|")
    if isinstance(value, list | tuple | np.ndarray):
        items = list(value)
        if len(items) <= 12:
            return "(" + ", ".join(_value(v) for v in items) + ")"
        try:
            numeric = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            return f"{len(items)} entries, the first {_value(items[0])}"
        return f"{numeric.size} values from {_number(numeric.min())} to {_number(numeric.max())}"
    return str(value).replace("|", "\\|")


def _rows(result, prefix: str = "") -> list[tuple[str, str]]:
    if isinstance(result, dict):
        rows = []
        for key, value in result.items():
            label = f"{prefix} / {key}" if prefix else str(key)
            rows += _rows(value, label) if isinstance(value, dict) else [(label, _value(value))]
        return rows
    return [(prefix or "result", _value(result))]


def table(result) -> str:
    """The result of an exercise as a two-column Markdown table."""
    lines = ["| quantity | value |", "|---|---|"]
    lines += [f"| {key.replace('|', chr(92) + '|')} | {value} |" for key, value in _rows(result)]
    return "\n".join(lines)


def solutions(name: str) -> dict:
    """Run every exercise of tutorial ``name`` and glue ``solution-k`` (the table) and
    ``solution-k-figure`` (where the module draws one) for the page; returns the results."""
    import matplotlib.pyplot as plt
    from IPython.display import Markdown
    from myst_nb import glue

    module = load(name)
    results = {}
    for k, exercise in enumerate(exercises(module), start=1):
        results[k] = exercise()
        glue(f"solution-{k}", Markdown(table(results[k])), display=False)
        draw = getattr(module, f"figure_{k}", None)
        if draw is not None:
            fig = draw(results[k])
            glue(f"solution-{k}-figure", fig, display=False)
            plt.close(fig)
    return results
