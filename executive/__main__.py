"""``python -m executive`` is the ``iauv`` command line."""

import sys

from executive.cli import main

sys.exit(main())
