"""The scene-file reference, generated from the parser: every key of every table, its type, its default
and its allowed values, as ``dempoly.formats.scenefile`` reads them.

The parser has no table of keys: each table is read by typed getters of ``dempoly.formats.scenefile._Table``
(``number``, ``choice``, ``vector``, …) that name the key, its default and its range. ``keys()`` parses
one small scene file per variant (each wall shape, each placement, a polygon by vertices) with a
recording subclass of ``_Table`` in its place, so the reference lists exactly what the code reads. Units
are the one thing the code does not say; they are in ``UNITS``, and ``tests/test_docs.py`` fails when a
key has none.
"""

from __future__ import annotations

import dataclasses
import re
from contextlib import contextmanager
from pathlib import Path

from dempoly.contact import ContactParams
from dempoly.formats import scenefile
from dempoly.measures import MEASURES

# (table, key) -> unit; "" for a number without a unit, "—" for a word, a flag or a table
UNITS = {
    ("", "version"): "—",
    ("", "name"): "—",
    ("", "description"): "—",
    ("", "walls"): "—",
    ("", "bodies"): "—",
    ("scene", "gravity"): "m/s²",
    ("scene", "tilt_deg"): "°",
    ("scene", "thickness"): "m",
    ("contact", "Y"): "N/m",
    ("contact", "gamma_n"): "",
    ("contact", "mu"): "",
    ("contact", "k_t"): "",
    ("contact", "length"): "—",
    ("contact", "tensile"): "—",
    ("run", "duration"): "s",
    ("run", "dt"): "s",
    ("run", "dt_fraction"): "",
    ("run", "dt_check"): "—",
    ("run", "integrator"): "—",
    ("run", "engine"): "—",
    ("run", "seed"): "—",
    ("run", "skin"): "m",
    ("walls", "shape"): "—",
    ("walls", "velocity"): "m/s",
    ("walls", "omega"): "rad/s",
    ("walls", "pivot"): "m",
    ("walls", "vertices"): "m",
    ("walls", "center"): "m",
    ("walls", "size"): "m",
    ("walls", "angle_deg"): "°",
    ("walls", "radius"): "m",
    ("walls", "thickness"): "m",
    ("walls", "segments"): "",
    ("bodies", "placement"): "—",
    ("bodies", "sides"): "",
    ("bodies", "radius"): "m",
    ("bodies", "vertices"): "m",
    ("bodies", "angle_deg"): "°",
    ("bodies", "density"): "kg/m³",
    ("bodies", "fixed"): "—",
    ("bodies", "rotation"): "—",
    ("bodies", "velocity"): "m/s",
    ("bodies", "position"): "m",
    ("bodies", "omega"): "rad/s",
    ("bodies", "origin"): "m",
    ("bodies", "rows"): "",
    ("bodies", "columns"): "",
    ("bodies", "spacing"): "m",
    ("bodies", "hexagonal"): "—",
    ("bodies", "count"): "",
    ("bodies", "region"): "m",
    ("bodies", "inside"): "—",
    ("bodies.inside", "center"): "m",
    ("bodies.inside", "radius"): "m",
    ("bodies", "source"): "m",
    ("bodies", "interval"): "s",
    ("bodies", "spread"): "m",
    ("bodies", "tether"): "—",
    ("bodies.tether", "k"): "N/m (N·m/rad on phi)",
    ("bodies.tether", "c"): "N·s/m (N·m·s/rad on phi)",
    ("bodies.tether", "dofs"): "—",
    ("output", "dir"): "—",
    ("output", "frames"): "",
    ("output", "vtk"): "—",
    ("output", "film"): "—",
    ("output", "film_field"): "—",
    ("output", "fps"): "1/s",
    ("output", "figures"): "—",
}

# tables: their own unit column reads "—"
for _table in ("scene", "contact", "run", "output", "measures"):
    UNITS[("", _table)] = "—"

# defaults the parser computes from other values (the recorded one belongs to the probe file)
DERIVED = {
    ("", "name"): "the file's name without `.toml`",
    ("walls", "thickness"): "0.2 × `radius`",
    ("bodies", "spacing"): "2.04 × the bounding radius",
    ("run", "skin"): "10 % of the mean bounding radius",
}

_FLOOR = '[[walls]]\nshape = "box"\ncenter = [0.0, -1e-3]\nsize = [40e-3, 2e-3]\n'
_ONE = "[[bodies]]\nsides = 12\nradius = 0.5e-3\nposition = [0.0, 1e-3]\n"

# one file per variant: (label, the TOML); the label names the variant in the reference
VARIANTS = {
    "walls": [
        (
            '`shape = "polygon"`',
            '[[walls]]\nshape = "polygon"\nvertices = [[-1, -1], [1, -1], [1, 0]]\n' + _ONE,
        ),
        ('`shape = "box"`', _FLOOR + _ONE),
        ('`shape = "ring"`', '[[walls]]\nshape = "ring"\nradius = 8e-3\n' + _ONE),
    ],
    "bodies": [
        ("`single`", _FLOOR + _ONE),
        (
            "`single` by `vertices`",
            _FLOOR + "[[bodies]]\nvertices = [[0, 0], [1e-3, 0], [0, 1e-3]]\nposition = [0.0, 1e-3]\n",
        ),
        (
            "`lattice`",
            _FLOOR + '[[bodies]]\nplacement = "lattice"\nsides = 6\nradius = 0.5e-3\norigin = [0.0, 1e-3]\n'
            "rows = 2\ncolumns = 2\n",
        ),
        (
            "`lattice` on tethers",
            _FLOOR + '[[bodies]]\nplacement = "lattice"\nsides = 6\nradius = 0.5e-3\norigin = [0.0, 1e-3]\n'
            'rows = 1\ncolumns = 2\ntether = {k = 100.0, c = 0.1, dofs = ["y"]}\n',
        ),
        (
            "`random`",
            _FLOOR + '[[bodies]]\nplacement = "random"\nsides = 6\nradius = 0.5e-3\ncount = 2\n'
            "region = [-5e-3, 0.0, 5e-3, 5e-3]\ninside = {center = [0.0, 0.0], radius = 5e-3}\n",
        ),
        (
            "`pour`",
            _FLOOR + "[[bodies]]\nsides = 6\nradius = 0.5e-3\nposition = [0.0, 1e-3]\nfixed = true\n"
            '[[bodies]]\nplacement = "pour"\nsides = 6\nradius = 0.5e-3\ncount = 2\nsource = [0.0, 5e-3]\n'
            "interval = 0.01\n",
        ),
    ],
}


def _toml(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    return repr(value)


def _file(body: str) -> str:
    contact = "\n".join(f"{f.name} = {_toml(f.default)}" for f in dataclasses.fields(ContactParams))
    return f"version = 1\n[contact]\n{contact}\n[run]\nduration = 0.01\n{body}\n[output]\n"


@dataclasses.dataclass
class Key:
    table: str
    name: str
    kind: str
    default: object = None
    required: bool = False
    allowed: str = ""


def _plain(where: str) -> str:
    return re.sub(r"\[\d+\]", "", where)


@contextmanager
def _recording(found: dict):
    original = scenefile._Table

    class Recording(original):
        def _note(self, name, kind, default=None, required=False, allowed=""):
            found[(self.where, name)] = Key(_plain(self.where), name, kind, default, required, allowed)

        def get(self, name, default=None, required=False):
            if (self.where, name) not in found:
                self._note(name, "any", default, required)
            return super().get(name, default, required)

        def number(self, name, default=None, *, required=False, positive=False, minimum=None):
            rule = "> 0" if positive else (f">= {minimum}" if minimum is not None else "")
            self._note(name, "number", default, required, rule)
            return super().number(name, default, required=required, positive=positive, minimum=minimum)

        def integer(self, name, default=None, *, required=False, minimum=None, maximum=None):
            bounds = (f">= {minimum}" if minimum is not None else "", f"<= {maximum}" if maximum else "")
            rule = " and ".join(r for r in bounds if r)
            self._note(name, "whole number", default, required, rule)
            return super().integer(name, default, required=required, minimum=minimum, maximum=maximum)

        def choice(self, name, choices, default=None, *, required=False):
            self._note(name, "choice", default, required, " \\| ".join(f"`{c}`" for c in choices))
            return super().choice(name, choices, default, required=required)

        def boolean(self, name, default=None):
            self._note(name, "true or false", default)
            return super().boolean(name, default)

        def string(self, name, default=""):
            self._note(name, "string", default)
            return super().string(name, default)

        def vector(self, name, default=None, *, size=2, required=False):
            self._note(name, f"{size} numbers", default, required)
            return super().vector(name, default, size=size, required=required)

        def points(self, name, *, required=False):
            self._note(name, "[[x, y], …], ≥ 3 points", None, required)
            return super().points(name, required=required)

        def table(self, name, required=False):
            self._note(name, "table", None, required)
            return super().table(name, required=required)

    scenefile._Table = Recording
    try:
        yield
    finally:
        scenefile._Table = original


def keys(tmp: Path) -> dict[str, list[Key]]:
    """Every key the parser reads, by table (and by variant for walls and bodies)."""
    tables: dict[str, dict] = {}
    with _recording(found := {}):
        path = tmp / "all.toml"
        path.write_text(_file(_FLOOR + _ONE))
        scenefile.load_scene_file(path)
    contact_defaults = {f.name: f.default for f in dataclasses.fields(ContactParams)}
    for (_, name), key in found.items():
        table = key.table
        if table == "contact":  # read only when present: its defaults are ContactParams'
            key.kind = {"length": "choice", "tensile": "true or false"}.get(name, "number")
            key.default = contact_defaults[name]
        if table not in ("walls", "bodies", "bodies.inside"):
            tables.setdefault(table, {})[name] = key
    for group, variants in VARIANTS.items():
        for label, body in variants:
            with _recording(found := {}):
                path = tmp / "variant.toml"
                path.write_text(_file(body))
                scenefile.load_scene_file(path)
            # the variant's table is the group's last one (a pour needs a body placed before it)
            last = max(int(w[len(group) + 1 : w.index("]")]) for w, _ in found if w.startswith(f"{group}["))
            for (where, name), key in found.items():
                if where.startswith(f"{group}[{last}]"):
                    tables.setdefault(f"{key.table} ({label})", {})[name] = key
    return {table: list(entries.values()) for table, entries in tables.items()}


def _default(key: Key) -> str:
    if key.required:
        return "**required**"
    if key.default is None:
        return "none"
    if isinstance(key.default, bool):
        return "`true`" if key.default else "`false`"
    if isinstance(key.default, str):
        return f'`"{key.default}"`' if key.default else '`""`'
    return f"`{key.default}`"


def _row(key: Key, used: str | None = None) -> str:
    unit = UNITS.get((key.table, key.name), "?")
    default = DERIVED.get((key.table, key.name)) or _default(key)
    cells = [f"`{key.name}`", key.kind, unit or "1", default, key.allowed or "—"]
    if used is not None:
        cells.append(used)
    return "| " + " | ".join(cells) + " |"


def markdown(tmp: Path) -> str:
    """The reference page."""
    found = keys(tmp)
    lines = [
        "# Scene-file reference",
        "",
        "Every key of every table of a scene file, generated when these pages were built from the code "
        "that reads them (`dempoly.formats.scenefile`): a key the parser reads is listed, with the type, "
        "default and range the parser checks, so the page cannot drift from the code. Units are SI (1: a "
        "pure number, —: a word, a flag or a table). The [user guide to scenes](scenes.md) explains how the "
        "tables work together; the [gallery](gallery.md) shows complete files.",
        "",
    ]
    header = "| key | type | unit | default | allowed |"
    for table in ("", "scene", "contact", "run", "output"):
        title = "The top level" if table == "" else f"`[{table}]`"
        lines += [f"## {title}", "", header, "|---|---|---|---|---|"]
        lines += [_row(key) for key in found[table]] + [""]
    for group, heading in (
        ("walls", "`[[walls]]`"),
        ("bodies", "`[[bodies]]`"),
        ("bodies.inside", "`inside` of a random `[[bodies]]` table"),
    ):
        variants = [t for t in found if t.split(" (")[0] == group]
        labels = [t.split(" (", 1)[1][:-1] for t in variants]
        merged: dict[str, tuple[Key, list[str]]] = {}
        for table, label in zip(variants, labels, strict=True):
            for key in found[table]:
                entry = merged.setdefault(key.name, (key, []))
                entry[1].append(label)
                if key.required:
                    merged[key.name] = (key, entry[1])
        lines += [f"## {heading}", ""]
        if group == "bodies":
            lines += ["A body's shape is `sides` and `radius` (a regular polygon) or `vertices`.", ""]
        lines += [header[:-1] + "| used with |", "|---|---|---|---|---|---|"]
        for key, used in merged.values():
            lines.append(_row(key, "every table" if len(used) == len(labels) else ", ".join(used)))
        lines.append("")
    lines += [
        "## `[measures]`",
        "",
        "Recorded at every frame and at the end (`dempoly.measures.MEASURES`); a measure without "
        "parameters is switched on with `= true`.",
        "",
        "| measure | unit | parameters |",
        "|---|---|---|",
    ]
    for name, (_, unit, wanted) in MEASURES.items():
        lines.append(f"| `{name}` | {unit} | {', '.join(f'`{p}`' for p in wanted) or '`= true`'} |")
    return "\n".join(lines) + "\n"
