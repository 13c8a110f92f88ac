"""``python -m qjax``: the ``qjax`` command line (see :mod:`qjax.cli._main`)."""

import sys

from qjax.cli import main

if __name__ == "__main__":
    sys.exit(main())
