"""``python -m dempoly``: the ``dempoly`` command."""

import sys

from dempoly.cli import main

sys.exit(main())
