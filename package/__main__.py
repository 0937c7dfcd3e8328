"""``python -m freeswing``: the freeswing command line."""

import sys

from freeswing.entry import main

sys.exit(main())
