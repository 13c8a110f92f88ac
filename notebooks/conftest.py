"""The notebooks run as tests (nbmake) at the ``ci`` size.

Each notebook's first code cell, tagged ``parameters``, reads its size from
``QJAX_NOTEBOOK_SIZE``: ``full`` (the default, what a reader gets and what
``notebooks/execute.py`` writes) or ``ci`` (small and fast). nbmake's kernels
inherit this process's environment. The setting lives here, not in
``tests/conftest.py``, because pytest loads a folder's conftest only when it
collects that folder: ``pytest notebooks`` never reads ``tests/conftest.py``.
"""

import os

os.environ.setdefault("QJAX_NOTEBOOK_SIZE", "ci")
