"""Test-wide settings: strict JAX ranks, quiet Gymnasium, JAX-friendly hypothesis."""

from __future__ import annotations

import os
import sys
import warnings

import hypothesis
import jax
import pytest

# As equinox's tests do: an implicit rank promotion (e.g. adding a (4,) array
# to a (4, 1) one) is an error, so shape mistakes cannot hide behind
# broadcasting.
jax.config.update("jax_numpy_rank_promotion", "raise")

# `import article_reference` from the test modules, however pytest is invoked.
TESTS_DIR = os.path.dirname(os.path.abspath(__file__))
if TESTS_DIR not in sys.path:
    sys.path.insert(0, TESTS_DIR)

# Gymnasium warns that CartPole-v0 is out of date; the article uses it on purpose.
CARTPOLE_V0_WARNING = r"ignore:.*CartPole-v0 is out of date.*:DeprecationWarning"
# rlax imports tensorflow_probability, which still touches a deprecated JAX API.
TFP_WARNING = r"ignore:jax.core.pytype_aval_mappings is deprecated:DeprecationWarning"
warnings.filterwarnings(
    "ignore", message=r".*CartPole-v0 is out of date.*", category=DeprecationWarning
)

# JAX compiles on the first call of each shape, which can take longer than
# hypothesis' default 200 ms deadline; the number of examples stays modest
# so that every test file runs in seconds.
hypothesis.settings.register_profile(
    "qjax",
    deadline=None,
    max_examples=200,
    suppress_health_check=[hypothesis.HealthCheck.too_slow],
)
hypothesis.settings.register_profile(
    "qjax-thorough", parent=hypothesis.settings.get_profile("qjax"), max_examples=2000
)
hypothesis.settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "qjax"))


def pytest_configure(config) -> None:
    # pytest resets warning filters around every test; register this one with it.
    config.addinivalue_line("filterwarnings", CARTPOLE_V0_WARNING)
    config.addinivalue_line("filterwarnings", TFP_WARNING)


@pytest.fixture(autouse=True, scope="module")
def _release_compiled_programs():
    """Drops JAX's compiled programs after each test module.

    The suite compiles hundreds of programs in one process; a module's
    programs are not reused by the next one, and releasing them keeps the
    process's compiled code (and XLA's memory for it) from piling up.
    """
    yield
    jax.clear_caches()


def pytest_collection_modifyitems(config, items) -> None:
    """Files with slow tests, and the notebooks, run first.

    Under ``--dist loadfile`` each of the two workers takes the next whole
    file when it is free, in collection order. A long file collected last
    leaves one worker running it alone at the end, so the long ones go first
    and the many short files fill in around them. (The order within a file is
    kept, and so is every test.)
    """

    slow_files = {
        item.fspath for item in items if item.get_closest_marker("slow") is not None
    }

    def rank(item) -> int:
        if item.fspath.basename in LONGEST:
            return 0
        if item.fspath in slow_files:
            return 1
        return 2 if str(item.fspath).endswith(".ipynb") else 3

    items.sort(key=rank)


# The longest files (each several minutes in `pytest --durations`), started
# before the other slow ones. Only an order: a file missing here runs all the same.
LONGEST = (
    "test_benchmark_smoke.py",
    "test_golden_modes.py",
    "test_article.py",
)
