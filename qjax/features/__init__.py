"""Features: the article's discretizer, a Box task's features to a table row.

* ``_buckets``: the float32 values where the article's bucket index steps up
  (:func:`bucket_edges`, :func:`edges_for`), found once on the host;
* ``_discretize``: :func:`bucketize` (one bucket per feature),
  :func:`flat_index` (the table row of those buckets) and
  :func:`discrete_row` (a Discrete task's row);
* ``_tiles``: tile coding (:func:`tile_rows`: one active tile in each of
  several offset grids, with :func:`tile_displacements` and
  :func:`tiles_per_tiling`), Sutton & Barto's section 9.5.4.

They take bucket counts, bounds and edges, not a :class:`~qjax.Config`, and
import nothing of qjax but its argument checks; ``qjax.training.discretize``,
``qjax.training.state_index`` and ``qjax.training.table_row`` read them from a config.
"""

from qjax.features._buckets import article_index, bucket_edges, edges_for
from qjax.features._discretize import bucketize, discrete_row, flat_index
from qjax.features._tiles import tile_displacements, tile_rows, tiles_per_tiling

__all__ = [
    "article_index",
    "bucket_edges",
    "bucketize",
    "discrete_row",
    "edges_for",
    "flat_index",
    "tile_displacements",
    "tile_rows",
    "tiles_per_tiling",
]
