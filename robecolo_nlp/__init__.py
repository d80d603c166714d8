"""robecolo_nlp: optimal design of robots under material uncertainty.

Reference case: the RobEcolo wooden five-bar robot.  Data flow:
spec -> kinematics / camera / FE models -> problem builder -> solver
(chosen by a settings file) -> result -> verification and plots.
"""
from .errors import SolveError, SpecError
from .spec import LengthDesign, load_spec

__version__ = "0.1.0"
__all__ = ["LengthDesign", "SolveError", "SpecError", "load_spec", "__version__"]
