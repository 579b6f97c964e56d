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
