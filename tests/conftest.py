import numpy as np
import pytest

from robecolo_nlp import constraints as cons
from robecolo_nlp.spec import load_spec


@pytest.fixture(scope="session")
def spec():
    return load_spec()


@pytest.fixture(scope="session")
def params(spec):
    return cons.ModelParameters.from_spec(spec)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
