"""Sensing on hand-built maps (SPEC section 3), and the sensing kernel against its reference."""

import numpy as np
import pytest

from mazex.kernels import sense
from mazex.kernels.reference import sense_ref

from conftest import grid_from


def seen_after(grid, pos, r=2):
    known = np.full((1, 1) + grid.shape, -1, dtype=np.int8)
    sense(known, grid[None], np.array([[pos]]), 0, r, np.array([True]))
    return known[0, 0]


def test_rays_stop_at_walls_and_diagonals_pass_beside_walls():
    g = grid_from("""
        #######
        #.....#
        #.#...#
        #..#..#
        #.....#
        #.....#
        #######
    """)
    k = seen_after(g, (3, 2))  # wall right of the agent at (3, 3), wall above at (2, 2)
    assert k[3, 2] == 0
    assert k[3, 3] == 1 and k[3, 4] == -1          # east ray stops at the wall
    assert k[2, 2] == 1 and k[1, 2] == -1          # north ray stops at the wall at (2, 2)
    assert k[4, 3] == 0 and k[5, 4] == 0           # SE diagonal not blocked by walls beside it
    assert k[2, 3] == 0 and k[1, 4] == 0           # NE diagonal passes between (2,2) and (3,3)
    assert k[3, 1] == 0 and k[3, 0] == 1           # west ray: free then border wall
    assert k[5, 2] == 0 and k[4, 2] == 0           # south ray, two cells
    assert k[2, 1] == 0 and k[1, 0] == 1           # NW diagonal
    assert (k != -1).sum() == 1 + 16 - 2           # own cell + 16 ray cells, two lost behind walls


def test_grid_edges_and_off_ray_cells():
    g = np.zeros((4, 4), dtype=np.int8)
    k = seen_after(g, (0, 0))
    assert k[0, 1] == 0 and k[0, 2] == 0 and k[1, 1] == 0 and k[2, 2] == 0
    assert k[1, 2] == -1 and k[2, 1] == -1  # not on any ray
    assert k[0, 3] == -1                    # beyond range 2


def test_view_range_one_sees_at_most_eight():
    g = np.zeros((5, 5), dtype=np.int8)
    k = seen_after(g, (2, 2), r=1)
    assert (k != -1).sum() == 9


@pytest.mark.parametrize("view_range", [1, 2, 4])
def test_kernel_matches_reference(view_range):
    rng = np.random.default_rng(view_range)
    truth = (rng.random((5, 12, 10)) < 0.3).astype(np.int8)
    known = rng.integers(-1, 3, (5, 3, 12, 10)).astype(np.int8)
    pos = np.stack([rng.integers(0, 12, (5, 3)), rng.integers(0, 10, (5, 3))], 2)
    active = np.array([1, 1, 0, 1, 1], dtype=bool)
    a, b = known.copy(), known.copy()
    sense(a, truth, pos, 1, view_range, active)
    sense_ref(b, truth, pos, 1, view_range, active)
    assert np.array_equal(a, b)
