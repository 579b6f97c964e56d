"""The comm models beyond broadcast (issue 12, item 1): ``lossy``, ``line-of-sight`` and ``delta``.

Hand-worked cases of their rules, the issue's equivalences (``lossy`` with ``loss=0`` is broadcast
run for run; ``delta`` has broadcast's rounds and cost with fewer bits; ``line-of-sight`` on a map
without interior walls is broadcast), each kernel form against its numpy form run for run (the
whole-run kernel, and the per-round kernels beside a selector without a form), and the CLI."""

import json

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from conftest import grid_from
from mazex.cli.app import app
from mazex.core import ExperimentConfig, ModelOptions, run_batch
from mazex.core.plugins import Entry, build_registry
from mazex.core.streams import World, uniform
from mazex.kernels import exchange_maps
from mazex.plugins.delta import exchange_counting
from mazex.plugins.line_of_sight import clear_lines
from mazex.plugins.lossy import SALT

runner = CliRunner()
SAME = ("rounds", "exploration_cost", "coverage_curve", "agent_distance", "map_quality", "completed")


def strip(rows, drop=("comm", "comm_params")):
    return [{k: v for k, v in r.items() if "seconds" not in k and k != "exploration_time"
             and k not in drop} for r in rows]


def both_paths(config, seeds, registry=None):
    fused = run_batch(config, seeds, registry=registry)
    plain = run_batch(ExperimentConfig(**{**config.__dict__, "options": ModelOptions(fused=False)}),
                      seeds, registry=registry)
    return fused, plain


# --------------------------------------------------------------------------- delta's count
def test_exchange_counting_is_the_exchange_and_counts_new_cells_by_hand():
    # two agents on a 1 x 5 strip (inside a wall ring): a knows cells 1-2, b knows 2-4
    known = np.full((1, 2, 3, 7), -1, dtype=np.int8)
    known[:, :, [0, 2], :] = 1
    known[:, :, :, [0, 6]] = 1
    known[0, 0, 1, 1:3] = 0
    known[0, 1, 1, 2:5] = 0
    pos = np.array([[[1, 1], [1, 4]]], dtype=np.int32)
    link = np.ones((1, 2, 2), dtype=bool)
    pairs, cells = exchange_counting(known, pos, link, np.array([True]))
    # a gains cells 3 and 4 (b's 4 is its agent mark), b gains cell 1 (a's mark): 3 cells
    assert pairs.tolist() == [2] and cells.tolist() == [3]
    assert known[0, 0, 1].tolist() == [1, 2, 0, 0, 2, -1, 1]
    assert known[0, 1, 1].tolist() == [1, 2, 0, 0, 2, -1, 1]


def test_exchange_counting_equals_the_kernel_exchange_on_random_maps():
    rng = np.random.default_rng(4)
    for _ in range(20):
        b, a, h, w = 3, 4, 7, 8
        known = rng.choice(np.array([-1, -1, 0, 1, 2], dtype=np.int8), size=(b, a, h, w))
        pos = np.stack([rng.integers(0, h, (b, a)), rng.integers(0, w, (b, a))], axis=-1).astype(np.int32)
        link = rng.random((b, a, a)) < 0.6
        active = rng.random(b) < 0.8
        mine, theirs = known.copy(), known.copy()
        pairs, cells = exchange_counting(mine, pos, link, active)
        want = exchange_maps(theirs, pos, link, active)
        assert np.array_equal(mine, theirs) and pairs.tolist() == want.tolist()
        assert (cells <= pairs * h * w).all() and (cells[~active] == 0).all()


# --------------------------------------------------------------------------- the line rule
def test_line_of_sight_by_hand():
    open5 = grid_from("""
        #######
        #.....#
        #.....#
        #.....#
        #.....#
        #.....#
        #######""")

    def clear(grid, a, b):
        return bool(clear_lines(grid[None], np.array([[a, b]], dtype=np.int32))[0, 0, 1])

    assert clear(open5, (1, 1), (5, 5)) and clear(open5, (1, 1), (3, 5))
    centre = open5.copy()
    centre[3, 3] = 1
    assert not clear(centre, (3, 1), (3, 5))        # straight through the wall
    assert not clear(centre, (1, 1), (5, 5))        # the diagonal passes the wall's cell
    assert clear(centre, (1, 1), (2, 5))            # passes above it: cells (1,1..3), (2,3..5)
    assert not clear(centre, (2, 1), (4, 5))        # through the centre cell (3, 3)
    corner = open5.copy()
    corner[1, 2] = 1                                # one wall beside the corner (1.5, 1.5)
    assert not clear(corner, (1, 1), (2, 2))        # the supercover takes both side cells
    assert clear(corner, (2, 1), (3, 2))            # the same step one row lower
    # (1,1)-(2,5) crosses the row line in the middle of column 3: cells (1, 1..3), (2, 3..5),
    # so a wall at (2, 2) is not on it; (1,1)-(2,4) crosses it exactly at the corner of columns
    # 2 and 3, whose side cells (1, 3) and (2, 2) both count
    graze = open5.copy()
    graze[2, 2] = 1
    assert clear(graze, (1, 1), (2, 5)) and not clear(graze, (1, 1), (2, 4))
    assert not clear(graze, (1, 1), (3, 3))


def test_line_of_sight_is_symmetric_on_random_grids():
    rng = np.random.default_rng(7)
    for _ in range(30):
        truth = (rng.random((2, 12, 13)) < 0.3).astype(np.int8)
        pos = np.stack([rng.integers(0, 12, (2, 9)), rng.integers(0, 13, (2, 9))], axis=-1).astype(np.int32)
        truth[np.arange(2)[:, None], pos[..., 0], pos[..., 1]] = 0  # agents stand on free cells
        m = clear_lines(truth, pos)
        assert np.array_equal(m, m.transpose(0, 2, 1))
        assert m[:, np.arange(9), np.arange(9)].all()


# --------------------------------------------------------------------------- lossy's draws
def test_lossy_draws_by_hand(registry):
    comm = registry.create("comm", "lossy", {"loss": "0.5", "range": "100"})
    truth = np.zeros((2, 9, 9), dtype=np.int8)
    comm.world = World(truth=truth, seeds=np.array([11, 12]), rounds=np.array([3, 0], dtype=np.int32))
    comm.setup(9, 9)
    pos = np.array([[[1, 1], [1, 2], [1, 3]]] * 2, dtype=np.int32)
    comm.world.step = 1
    link = comm.link(pos)
    for n, (seed, rnd) in enumerate(((11, 3), (12, 0))):
        for a in range(3):
            for b in range(3):
                draw = uniform(seed, rnd, a, SALT + (1 + 1) * 3 + b)[0]
                assert link[n, a, b] == (draw >= 0.5)
    comm.world.step = 2  # another exchange: other draws
    assert not np.array_equal(comm.link(pos), link) or not link.any()


# --------------------------------------------------------------------------- the proofs
CONFIGS = [("cu-lvp", 4, 0.85), ("nf", 3, 0.15), ("hedac", 4, 0.85)]


@pytest.mark.parametrize("selector,agents,prob", CONFIGS)
def test_lossy_without_loss_is_broadcast_run_for_run(selector, agents, prob):
    config = ExperimentConfig(selector=selector, agents=agents, size=15, obstacle_prob=prob)
    want = strip(run_batch(config, [0, 1, 2]))
    got = strip(run_batch(ExperimentConfig(**{**config.__dict__, "comm": "lossy",
                                               "comm_params": {"loss": "0"}}), [0, 1, 2]))
    assert got == want


def test_lossy_loses_exchanges_and_their_bits():
    base = ExperimentConfig(selector="cu-lvp", agents=4, size=15)
    broadcast = run_batch(base, range(4))
    some = run_batch(ExperimentConfig(**{**base.__dict__, "comm": "lossy",
                                         "comm_params": {"loss": "0.5"}}), range(4))
    every = run_batch(ExperimentConfig(**{**base.__dict__, "comm": "lossy",
                                          "comm_params": {"loss": "1"}}), range(4))
    assert [r["comm_cost_bits"] for r in every] == [0, 0, 0, 0]  # nothing delivered, nothing paid
    assert all(r["completed"] for r in every)  # groups still merge maps in the goal update
    assert sum(r["comm_cost_bits"] for r in some) < sum(r["comm_cost_bits"] for r in broadcast)
    assert strip(some) != strip(broadcast)


@pytest.mark.parametrize("selector,agents,prob", CONFIGS[:2])
def test_delta_is_broadcast_with_fewer_bits(selector, agents, prob):
    config = ExperimentConfig(selector=selector, agents=agents, size=15, obstacle_prob=prob)
    want = run_batch(config, range(4))
    got = run_batch(ExperimentConfig(**{**config.__dict__, "comm": "delta"}), range(4))
    for g, w in zip(got, want):
        assert all(g[k] == w[k] for k in SAME)
        assert 0 < g["comm_cost_bits"] < w["comm_cost_bits"]
    # header_bits is paid once per ordered pair: a bigger header costs exactly pairs x 1000 more
    big = run_batch(ExperimentConfig(**{**config.__dict__, "comm": "delta",
                                        "comm_params": {"header_bits": "1064"}}), range(4))
    pairs = [w["comm_cost_bits"] // (2 * 15 * 15) for w in want]
    assert [b["comm_cost_bits"] - g["comm_cost_bits"] for b, g in zip(big, got)] == \
        [1000 * p for p in pairs]


def open_factory(agents):
    grid = np.ones((15, 15), dtype=np.int8)
    grid[1:-1, 1:-1] = 0

    def factory(seed):
        rng = np.random.default_rng(seed)
        cells = np.argwhere(grid == 0)
        return grid.copy(), cells[rng.choice(len(cells), agents, replace=False)].astype(np.int32)

    return factory


def test_line_of_sight_without_interior_walls_is_broadcast():
    for selector in ("cu-lvp", "nf"):
        config = ExperimentConfig(selector=selector, agents=4, size=15)
        factory = open_factory(4)
        want = strip(run_batch(config, range(3), maze_factory=factory))
        got = strip(run_batch(ExperimentConfig(**{**config.__dict__, "comm": "line-of-sight"}),
                              range(3), maze_factory=factory))
        assert got == want
    # in a maze the walls do block: pairs within range that cannot see each other
    from mazex.core import make_run

    grid, _ = make_run(0, 15, 0.85, 1)
    free = np.argwhere(grid == 0)
    rng = np.random.default_rng(0)
    pos = free[rng.choice(len(free), 12, replace=False)][None].astype(np.int32)
    near = np.abs(pos[:, :, None] - pos[:, None, :]).sum(axis=-1) <= 3
    seen = clear_lines(grid[None].astype(np.int8), pos)
    assert (near & ~seen).any() and (near & seen).sum() > 12


# --------------------------------------------------------------------------- kernel = numpy
KERNEL_CASES = [
    ("lossy", {"loss": "0.3"}, "cu-lvp", 4, 0.85),
    ("lossy", {"loss": "0.3", "range": "5"}, "hedac", 3, 0.15),
    ("delta", {"header_bits": "16"}, "cu-lvp", 4, 0.15),
    ("line-of-sight", {}, "cu-lvp", 4, 0.15),
    ("line-of-sight", {"range": "6"}, "nf", 5, 0.85),
]


@pytest.mark.parametrize("comm,params,selector,agents,prob", KERNEL_CASES)
def test_kernel_form_equals_numpy_form(comm, params, selector, agents, prob):
    config = ExperimentConfig(selector=selector, agents=agents, size=15, obstacle_prob=prob,
                              comm=comm, comm_params=params)
    fused, plain = both_paths(config, [0, 3, 8])
    assert strip(fused, ()) == strip(plain, ())
    assert any(r["comm_cost_bits"] > 0 for r in fused)


class _NoForm:
    """A selector without a kernel form (its own select): the per-round kernels run the comm
    model's form beside it, the start's exchange runs in numpy."""


def test_kernel_form_beside_a_numpy_selector():
    from mazex.plugins.nf import NearestFrontier

    class Plain(NearestFrontier):
        name = "plain-nf"

        def select(self, ctx):
            return super().select(ctx)

    reg = build_registry()
    reg.entries["selector"]["plain-nf"] = Entry("selector", "plain-nf", Plain, "test", "0")
    for comm, params in (("lossy", {"loss": "0.4"}), ("delta", {}), ("line-of-sight", {})):
        config = ExperimentConfig(selector="plain-nf", agents=4, size=15, obstacle_prob=0.15,
                                  comm=comm, comm_params=params)
        fused, plain = both_paths(config, [1, 2], registry=reg)
        assert strip(fused, ()) == strip(plain, ()), comm
        ref = run_batch(ExperimentConfig(**{**config.__dict__, "selector": "nf"}), [1, 2])
        assert strip(fused, ("selector",)) == strip(ref, ("selector",)), comm


# --------------------------------------------------------------------------- the CLI
def test_explore_run_and_sweep_with_every_new_comm_model(tmp_path):
    for comm, param in (("lossy", "lossy.loss=0.2"), ("delta", "delta.header_bits=32"),
                        ("line-of-sight", "line-of-sight.range=5")):
        r = runner.invoke(app, ["run", "--selector", "nf", "--size", "15", "--comm", comm,
                                "--param", param, "--json"])
        assert r.exit_code == 0, r.output
        row = json.loads(r.stdout)
        name, _, value = param.partition("=")
        assert row["comm"] == comm and str(row["comm_params"][name.split(".")[1]]) in (value, str(float(value)))
    out = tmp_path / "radios"
    r = runner.invoke(app, ["-q", "sweep", "--selector", "nf,cu-lvp",
                            "--comm", "broadcast,lossy,delta,line-of-sight",
                            "--param", "lossy.loss=0,0.5", "--agents", "3", "--size", "15",
                            "--obstacle-prob", "0.85", "--reps", "2", "--workers", "1",
                            "--out", str(out)])
    assert r.exit_code == 0, r.output
    df = pd.read_parquet(out)
    assert len(df) == 2 * 5 * 2 and df["error"].isna().all()
    assert (df.groupby("rep")["seed"].nunique() == 1).all()
    assert set(df.loc[df["comm"] == "lossy", "param_comm_loss"]) == {0.0, 0.5}
    assert df.loc[df["comm"] != "lossy", "param_comm_loss"].isna().all()
    key = ["selector", "rep"]
    b = df[df["comm"] == "broadcast"].set_index(key)
    lossless = df[(df["comm"] == "lossy") & (df["param_comm_loss"] == 0)].set_index(key)
    delta = df[df["comm"] == "delta"].set_index(key)
    assert (lossless["comm_cost_bits"] == b["comm_cost_bits"]).all()
    assert (delta["rounds"] == b["rounds"]).all() and (delta["comm_cost_bits"] < b["comm_cost_bits"]).all()
    bad = runner.invoke(app, ["run", "--comm", "lossy", "--param", "lossy.loss=2", "--size", "9"])
    assert bad.exit_code == 2 and "must be in [0, 1]" in bad.stderr
