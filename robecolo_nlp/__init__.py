"""robecolo_nlp: optimal design of robots under material uncertainty.

Reference case: the RobEcolo wooden five-bar robot.  Data flow:
spec -> kinematics / camera / FE models -> problem builder -> solver
(chosen by a settings file) -> result -> verification and plots.
"""
from .api import check_lengths, montecarlo, solve_lengths, solve_topology
from .errors import SolveError, SpecError
from .spec import LengthDesign, load_spec

__version__ = "0.1.0"
__all__ = ["LengthDesign", "SolveError", "SpecError", "check_lengths", "load_spec",
           "montecarlo", "solve_lengths", "solve_topology", "__version__"]
