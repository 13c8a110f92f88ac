"""``python -m qjax``: the ``qjax`` command line (see :mod:`qjax._cli`)."""

import sys

from qjax._cli import main

if __name__ == "__main__":
    sys.exit(main())
