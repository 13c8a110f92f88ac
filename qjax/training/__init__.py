"""The training loop and greedy rollouts.

* ``_train``: ``train(key, config) -> TrainResult``, one transition at a time
  in chunks of ``lax.scan``, composed at trace time from the config's
  environment adapter and algorithm;
* ``_rows``: a config's table row (``discretize``, ``state_index``,
  ``table_row``: :mod:`qjax.features` read from a :class:`~qjax.Config`);
* ``_tables``: how a small Q-table is carried through the loop body;
* ``_random``: per-transition random bits (JAX's threefry, written out);
* ``_schedules``: the article's per-episode rate decay as an optax schedule;
* ``_metrics``: Gym's "episodes before solve";
* ``_rollout``: greedy episodes (``rollout``, ``evaluate``).

The loop's pieces (``init_state``, ``run_chunk``, ``finalize``) are
documented in :mod:`qjax.internal`.
"""
