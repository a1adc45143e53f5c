"""``python -m iauv`` is the ``iauv`` command line (an entry point: nothing imports this module)."""

import sys

from iauv.tools.cli import main

sys.exit(main())
