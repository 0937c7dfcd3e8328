"""``python -m freeswing``: the freeswing command line."""

import sys

from freeswing.scenarios.cli import main

sys.exit(main())
