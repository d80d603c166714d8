"""Shared fixtures: the shipped spec, and the coarse solves that many tests read.

Each solve runs once per session (``scope="session"``); tests that only read
its result share it.  ``-m "not slow"`` skips the long ones while iterating.
"""
import numpy as np
import pytest

from robecolo_nlp.lengths import constraints as cons
from robecolo_nlp.spec import load_spec

#: the paper's lengths (Table 2) and the rectangle our judge finds for them
PAPER_RECTANGLE = {"x_min": -0.4, "x_max": 0.4, "y_min": 0.286, "y_max": 0.486}


#: fixtures that run a solve (a link-length solve, 4 mm topology solves, the quick cascade,
#: the prototype's part): a test that uses one is marked ``solve``
SOLVE_FIXTURES = {"lengths_coarse", "topology_coarse", "quick_run", "design4", "report4"}


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: takes more than ~5 s; skip with -m 'not slow'")
    config.addinivalue_line("markers", "solve: runs or reads a solve; make test-quick skips "
                                       "it with -m 'not slow and not solve'")


def pytest_collection_modifyitems(items):
    for item in items:
        if SOLVE_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.solve)


@pytest.fixture(scope="session")
def spec():
    return load_spec()


@pytest.fixture(scope="session")
def params(spec):
    return cons.ModelParameters.from_spec(spec)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture(scope="session")
def lengths_coarse(spec, params):
    """The link-length problem from the reference start, 5 x 2 samples, ipopt.toml."""
    from robecolo_nlp.lengths.solve import solve_lengths
    from robecolo_nlp.solvers.config import load_solver_config

    return solve_lengths(spec, params, load_solver_config("ipopt.toml"),
                         starts=[spec.reference_design], sampling=(5, 2), log=lambda *a: None)


@pytest.fixture(scope="session")
def paper_lengths():
    from robecolo_nlp.topology.robot import Lengths

    return Lengths(0.125, 0.28, 0.4, dict(PAPER_RECTANGLE), "paper")


@pytest.fixture(scope="session")
def topology_coarse(spec, paper_lengths):
    """(spec at 4 mm, link model, {k: TopologyResult}) for k = 2, 3, 5, the default topology
    solver (ipopt.toml), cold starts."""
    from robecolo_nlp.solvers.config import load_solver_config
    from robecolo_nlp.topology.inputs import TopologyInputs, with_element_size
    from robecolo_nlp.topology.solve import solve_topology

    s = with_element_size(spec, 0.004)
    model = TopologyInputs.of(s).link_model(paper_lengths.l1)
    cfg = load_solver_config("ipopt.toml")
    solved = {k: solve_topology(s, paper_lengths, k, cfg, model=model, log=lambda *a: None)
              for k in (2.0, 3.0, 5.0)}
    return s, model, solved
