"""robecolo_nlp: optimal design of robots under material uncertainty.

Reference case: the RobEcolo wooden five-bar robot.  Data flow:
spec -> models (``model``) -> problem builders (``lengths``, ``topology``) ->
solver driver chosen by a settings file (``solvers``) -> typed results ->
verification (``checks``) and the application layer (``app``: API, cascade,
command line, plots, sweeps).
"""
from .app.api import (check_lengths, montecarlo, run_cascade, solve_lengths, solve_topology,
                      solver_config, sweep)
from .app.runner import make_runner
from .errors import SolveError, SpecError
from .lengths.result import LengthsResult
from .progress import show_progress
from .spec import LengthDesign, load_spec
from .topology.result import TopologyResult

__version__ = "0.4.0"
__all__ = ["LengthDesign", "LengthsResult", "SolveError", "SpecError", "TopologyResult",
           "check_lengths", "load_spec", "make_runner", "montecarlo", "run_cascade",
           "show_progress", "solve_lengths", "solve_topology", "solver_config", "sweep",
           "__version__"]
