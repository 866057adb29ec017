"""Two corrections to Sphinx's autosummary, which writes the API pages and their tables.

Summaries. autosummary's one-line summary is a docstring's first sentence, ended at the first full stop
followed by a space unless the words so far end in one of a few abbreviations (``e.g.``, ``i.e.``,
``et al.``, ``vs.``). The docstrings here cite the paper's figures and references ("Matuttis & Luding §2,
Fig. 1", "its refs. 6 and 15"), which cut their summaries at "Fig." and "refs."; `install` adds
`ABBREVIATIONS` to that list.

Modules named like a function. ``dempoly.overlap`` is a module and, as students import it, a function
(``from dempoly import overlap``); ``dempoly.heaps.build`` is a module and the function
``dempoly.heaps.build``. autosummary reads a dotted name as ``MODULE.ATTRIBUTE`` first, so the API
reference listed the functions where it names the modules: their pages documented one function and none
of the module's members, and every [source] link of the module whose function came first pointed at
anchors that did not exist. `install` makes a name that is a module of the package resolve to the
module.

Sphinx has no setting for either, so `install` replaces a module constant and wraps a private function
of ``sphinx.ext.autosummary`` (an AttributeError, loud, if a Sphinx version renames them);
``tests/test_docs.py`` checks both through Sphinx's own functions.
"""

from __future__ import annotations

import importlib
import importlib.util

ABBREVIATIONS = ("Fig.", "Figs.", "fig.", "Eq.", "Eqs.", "eq.", "ref.", "refs.", "Ref.", "Refs.", "cf.")
PACKAGE = "dempoly"


def is_module(name: str) -> bool:
    """True when ``name`` is a module of the package (whatever attribute of its parent has that name)."""
    if name != PACKAGE and not name.startswith(PACKAGE + "."):
        return False
    try:
        return importlib.util.find_spec(name) is not None
    except (ImportError, ValueError):  # a parent that is not a package: ``dempoly.scene.Scene.add_body``
        return False


def install() -> None:
    """Make autosummary read `ABBREVIATIONS` as words, not sentence ends, and a module's name as the
    module's. Installing twice changes nothing."""
    from sphinx.ext import autosummary

    known = autosummary.WELL_KNOWN_ABBREVIATIONS
    autosummary.WELL_KNOWN_ABBREVIATIONS = (*known, *(a for a in ABBREVIATIONS if a not in known))
    original = autosummary._import_by_name
    if getattr(original, "modules_first", False):
        return

    def import_by_name(name, *args, **kwargs):
        if is_module(name):
            module = importlib.import_module(name)
            parent = name.rpartition(".")[0]
            if not parent:
                return module, None, name
            return module, importlib.import_module(parent), parent  # as autosummary's MODULE.ATTRIBUTE
        return original(name, *args, **kwargs)

    import_by_name.modules_first = True
    autosummary._import_by_name = import_by_name
