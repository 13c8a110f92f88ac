"""``python -m qjax``: the ``qjax`` command line (see :mod:`qjax.cli._main`)."""

import sys

from qjax.cli import main
from qjax.cli._interrupts import install

if __name__ == "__main__":
    install()  # done already by qjax/__init__.py, which -m imports first
    sys.exit(main())
