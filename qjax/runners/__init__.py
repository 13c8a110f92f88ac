"""Runners: many seeds and many configs at once.

* ``_study``: ``study``/``Study``, sharded seed studies that skip stopped
  seeds, with progress and checkpoints;
* ``_sweep``: grid sweeps over config fields;
* ``_xla``: the XLA:CPU options that compile a loop chunk as one kernel;
* ``_cache``: the persistent compilation cache.
"""
