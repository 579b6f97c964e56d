"""Per-run random streams: counter-based, keyed by (seed, round, agent, salt), the same in numpy
and in kernels, and independent of the batch a run is in."""

import numpy as np

from mazex.core.streams import World, uniform


def test_draws_are_pinned_and_in_range():
    # pinned: a change here changes every randomised plugin's runs
    got = uniform([0, 1, 2**40], [0, 5, 7], 3, 11)
    assert got.tolist() == [0.6829578876742278, 0.5654789126805904, 0.7888959049800777]
    big = uniform(np.arange(20000), 0, 0, 0)
    assert ((big >= 0) & (big < 1)).all()
    assert abs(big.mean() - 0.5) < 0.01 and abs((big < 0.1).mean() - 0.1) < 0.01


def test_each_key_part_changes_the_draw():
    base = uniform(42, 3, 1, 7)[0]
    for args in ((43, 3, 1, 7), (42, 4, 1, 7), (42, 3, 2, 7), (42, 3, 1, 8)):
        assert uniform(*args)[0] != base


def test_a_run_draws_alike_in_any_batch():
    seeds = np.array([5, 9, 123456789], dtype=np.int64)
    rounds = np.array([0, 2, 4], dtype=np.int32)
    world = World(truth=np.zeros((3, 5, 5), np.int8), seeds=seeds, rounds=rounds)
    together = world.uniform(1, 2)
    alone = [World(np.zeros((1, 5, 5), np.int8), seeds[i:i + 1], rounds[i:i + 1]).uniform(1, 2)[0]
             for i in range(3)]
    assert together.tolist() == alone


def test_kernel_draws_equal_numpy_draws():
    from mazex.kernels import primitives
    from mazex.kernels.frame import Context
    from mazex.kernels.runtime import ensure_init

    ti = ensure_init()
    k = primitives.get()
    i64 = ti.types.ndarray(dtype=ti.i64, ndim=1)
    i32 = ti.types.ndarray(dtype=ti.i32, ndim=1)
    f64 = ti.types.ndarray(dtype=ti.f64, ndim=1)

    @ti.kernel
    def draw(seeds: i64, rounds: i32, agent: ti.i32, salt: ti.i32, out: f64):
        for n in range(out.shape[0]):
            out[n] = k.uniform(Context(seeds=seeds, rounds=rounds), n, agent, salt)

    rng = np.random.default_rng(3)
    seeds = rng.integers(0, 2**62, size=64, dtype=np.int64)
    rounds = rng.integers(0, 10**6, size=64).astype(np.int32)
    out = np.empty(64)
    for agent, salt in ((0, 0), (7, 123), (255, 2**30)):
        draw(seeds, rounds, agent, salt, out)
        assert np.array_equal(out, uniform(seeds, rounds, agent, salt))
