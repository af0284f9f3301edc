"""The ``ptctrl`` command line.

One module per command: a module exposes ``register(subparsers)``, which adds its
parser(s) and sets ``func=`` to a function ``(args) -> int``; :mod:`ptctrl.cli.main`
lists the modules in ``COMMANDS``. Commands raise :class:`~ptctrl.errors.PtctrlError`
for bad models, data or solver failures; ``main`` turns it into one line on stderr and
exit code 1.
"""

from ptctrl.cli.main import main

__all__ = ["main"]
