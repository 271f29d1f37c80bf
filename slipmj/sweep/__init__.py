"""The paper's parameter search: grids, Dask execution and resumable Parquet results.

- :mod:`slipmj.sweep.grid`: grid files (lists, ranges, Sobol/random boxes) to point arrays;
- :mod:`slipmj.sweep.batch`: what a worker does with a batch of points (one row per point);
- :mod:`slipmj.sweep.store`: the sweep directory (manifest + atomically written shards);
- :mod:`slipmj.sweep.runner`: submits the unfinished shards to Dask and writes them back.

``run_sweep(load_grid("grids/paper.toml"), "out")`` is what ``slipmj sweep`` does;
``read_sweep("out")`` gives the rows as a pyarrow Table.
"""

from slipmj.sweep.grid import AXES, Grid, load_grid, parse_grid
from slipmj.sweep.runner import SweepReport, run_sweep
from slipmj.sweep.store import SweepMismatchError, read_manifest, read_sweep, sweep_metadata

__all__ = ["AXES", "Grid", "SweepMismatchError", "SweepReport", "load_grid", "parse_grid",
           "read_manifest", "read_sweep", "run_sweep", "sweep_metadata"]
