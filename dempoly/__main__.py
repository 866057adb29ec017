"""``python -m dempoly``: the ``dempoly`` command."""

from dempoly.cli import console

console()
