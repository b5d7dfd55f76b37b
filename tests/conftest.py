import numpy as np
import pytest


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture(scope="session")
def body():
    from eyehand.body import build_humanoid

    return build_humanoid(1.75)
