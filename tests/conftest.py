import numpy as np
import pytest

from surrogates.data.build import build_synthetic


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory):
    """6 synthetic conditions at 32^3: speeds 1, 2, 3 m/s x angles 0, 40 deg."""
    path = tmp_path_factory.mktemp("data") / "tiny_32.h5"
    build_synthetic(path, 32, "1:3:1", "0:40:40")
    return path


@pytest.fixture(scope="session")
def small_dataset(tmp_path_factory):
    """12 synthetic conditions at 32^3 (4 speeds x 3 angles), for splits and training."""
    path = tmp_path_factory.mktemp("data") / "small_32.h5"
    build_synthetic(path, 32, "1:4:1", "0:40:20")
    return path


@pytest.fixture
def rng():
    return np.random.default_rng(1234)
