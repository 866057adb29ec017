"""``python -m dempoly.cli``: the ``dempoly`` command."""

import sys

from dempoly.cli.commands import main

sys.exit(main())
