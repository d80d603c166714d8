"""The topology tests' views of the shared coarse solves (``tests/conftest.py``)."""
import pytest


@pytest.fixture(scope="module")
def coarse(topology_coarse):
    """(spec at 4 mm, link model) of the shared coarse solves."""
    s, model, _ = topology_coarse
    return s, model


@pytest.fixture(scope="module")
def solved(topology_coarse):
    """{k: TopologyResult} of the shared coarse solves."""
    return topology_coarse[2]


@pytest.fixture(scope="module")
def PAPER(paper_lengths):
    return paper_lengths
