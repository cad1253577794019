"""Studies: grids of runs over config keys, on local cores or a Dask cluster.

``grid`` parses ``--vary KEY=START:STOP:N`` into axes and the points in grid order;
``points`` holds the per-point tasks (one ``simulate`` run, one what-if replay) and the
simulate summary ``beamrig simulate`` prints; ``runner`` maps a task over the points
(process pool or ``dask.distributed``), a failing point becoming an error row;
``table`` writes the results (CSV, Parquet, JSON) and picks the best point; ``plot``
draws the heatmap of two keys.  A study with its own metrics (``beamrig robustness``)
is a new task in ``points`` over the same ``grid`` and ``runner``.
"""

from .grid import Axis, grid_points, parse_vary
from .runner import run_grid

__all__ = ["Axis", "grid_points", "parse_vary", "run_grid"]
