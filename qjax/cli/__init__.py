"""The ``qjax`` command line: ``train``, ``evaluate`` and ``render``.

It parses flags and calls the library; it does not re-implement it.
"""

from qjax.cli._main import main

__all__ = ["main"]
