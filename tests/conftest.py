import os

import numpy as np
import pytest

# one Taichi thread: the kernel variant `make` compiles (tests/test_kernel_protocol.py runs two)
os.environ.setdefault("MAZEX_THREADS", "1")


@pytest.fixture(scope="session")
def registry():
    from mazex.core import default_registry

    return default_registry()


def grid_from(text: str) -> np.ndarray:
    """``#`` wall, ``.`` free -> int8 grid."""
    rows = [line.strip() for line in text.strip().splitlines()]
    return np.array([[1 if ch == "#" else 0 for ch in row] for row in rows], dtype=np.int8)


# --------------------------------------------------------------------------- Hypothesis profiles
# ``default`` (``make test``): few examples, derandomized (every run of the suite draws the same
# ones), no example database. ``long`` (MAZEX_HYPOTHESIS_PROFILE=long): 20 times as many, random.
# Tests ask for their number of examples through ``examples(n)``.
from hypothesis import HealthCheck, settings  # noqa: E402

settings.register_profile("default", deadline=None, derandomize=True, database=None, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
settings.register_profile("long", deadline=None, database=None, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
PROFILE = os.environ.get("MAZEX_HYPOTHESIS_PROFILE", "default")
settings.load_profile(PROFILE)
EXAMPLES_SCALE = {"default": 1, "long": 20}.get(PROFILE, 1)


def examples(n: int) -> int:
    """The examples a property test runs: ``n`` in the default profile, ``20 n`` in ``long``."""
    return n * EXAMPLES_SCALE
