"""``python -m ptctrl``: the same as the ``ptctrl`` command."""

import sys

from ptctrl.cli.main import main

sys.exit(main())
