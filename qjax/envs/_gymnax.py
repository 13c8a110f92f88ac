"""gymnax, imported without the plotting libraries of its renderers.

gymnax's package imports every environment it has, and a few of them import
``matplotlib.pyplot`` (Catch, FourRooms, MetaMaze, PointRobot) and seaborn
(Pong, which brings pandas and ``scipy.stats``) at their top, for their
``render`` methods. No qjax task renders through gymnax, yet every process
that builds a task paid those imports: about half of gymnax's import, 1.5 to
2 s of each fresh process (``python -X importtime -c "import gymnax"``).

:func:`import_gymnax` imports gymnax with those two modules deferred: each
stands in ``sys.modules`` as a :class:`Deferred` module until something
reads one of its attributes, which imports the real module, puts it back in
its place and answers from it. So ``import seaborn`` and
``matplotlib.pyplot.plot`` work as ever, in qjax (``qjax.rendering``) as in
a user's code, and only a process that never plots skips them. This is the
lazy import of the Python documentation's ``importlib.util.LazyLoader``
recipe, written as a stand-in because ``LazyLoader``'s module loads itself
as soon as ``import`` reads its ``__spec__`` (Python 3.11), which every
``import`` statement does.

Every qjax module that imports gymnax calls :func:`import_gymnax` first; a
process that imported gymnax (or the two modules) itself is left as it is.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
import threading
import types
from typing import Any

# The modules gymnax's environments import only for their render methods.
DEFERRED = ("seaborn", "matplotlib.pyplot")

_lock = threading.RLock()


class Deferred(types.ModuleType):
    """A module not imported yet: its first foreign attribute imports it.

    Stands in ``sys.modules[name]`` (and as the attribute of its parent
    package) with the real module's spec, so ``import name`` finds it and
    returns it without importing; reading any attribute it does not have
    imports the real module in its place and answers from that.

    Example:
      >>> import sys
      >>> from qjax.envs._gymnax import Deferred
      >>> stand_in = Deferred("json", spec=None)
      >>> stand_in.dumps([1]), type(sys.modules["json"]).__name__
      ('[1]', 'module')
    """

    def __init__(self, name: str, spec: Any):
        super().__init__(name)
        self.__spec__ = spec

    def __getattr__(self, attribute: str) -> Any:
        return getattr(self._qjax_load(), attribute)

    def __dir__(self) -> list[str]:
        return dir(self._qjax_load())

    def _qjax_load(self) -> types.ModuleType:
        name = self.__name__
        with _lock:
            if sys.modules.get(name) is self:
                del sys.modules[name]
            return importlib.import_module(name)


def _defer(name: str) -> None:
    """Puts a :class:`Deferred` stand-in for ``name`` in ``sys.modules``,
    unless it is imported already or cannot be found."""
    if name in sys.modules:
        return
    parent, _, child = name.rpartition(".")
    try:
        # Imports the parent package (matplotlib, which gymnax's Pong imports
        # itself for its colors), not the module.
        spec = importlib.util.find_spec(name)
    except (ImportError, ValueError):
        return
    if spec is None:
        return
    stand_in = Deferred(name, spec)
    sys.modules[name] = stand_in
    if parent:
        setattr(sys.modules[parent], child, stand_in)


def import_gymnax() -> types.ModuleType:
    """``import gymnax``, its renderers' plotting libraries deferred.

    Returns:
      The ``gymnax`` module.

    Example:
      >>> from qjax.envs._gymnax import import_gymnax
      >>> import_gymnax().make("FrozenLake-misc")[0].num_actions
      4
    """
    with _lock:
        if "gymnax" not in sys.modules:
            for name in DEFERRED:
                _defer(name)
        import gymnax
    return gymnax
