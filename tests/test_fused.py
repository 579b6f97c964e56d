"""The fused kernels (whole runs in one launch) give exactly the numpy path's runs.

``ModelOptions(fused=False)`` makes the engine call each selector's numpy ``select`` (or hedac's
``next_cells``) per agent (the reference path); the default runs the kernels composed from the
plugins' kernel forms (:mod:`mazex.kernels.frame`).
Whole runs must agree in every metric, the coverage curve included, for every built-in selector
and parameter setting.
"""

from pathlib import Path

import numpy as np
import pytest

from mazex.core import ExperimentConfig, ModelOptions, run_batch
from mazex.core.maps import load_map, run_map

ROOT = Path(__file__).resolve().parents[1]

CASES = [
    ("nf", {}),
    ("nf", {"tie_order": "row-major", "path_order": "durl"}),
    ("cu-mnm", {}),
    ("cu-mnm", {"keep_goal": "own", "tie_order": "row-major"}),
    ("cu-jgr", {}),
    ("cu-jgr", {"lambda": "0.1", "tie_order": "row-major"}),
    ("cu-jgr", {"path_order": "durl"}),
    ("cu-lvp", {}),
    ("cu-lvp", {"distinct_goals": "false", "lambda": "1.5"}),
    ("cu-lvp", {"tie_order": "row-major", "lambda": "0"}),
    ("cu-bso", {}),
    ("cu-bso", {"tie_order": "row-major"}),
    ("nf", {"partitioner": "none"}),
    ("hedac", {}),
    ("hedac", {"anti_collision": "false", "tie_order": "row-major"}),
    ("hedac", {"alpha": "2.5", "iterations": "7"}),
    ("hedac", {"alpha": "0.5", "iterations": "40"}),
    ("hedac", {"partitioner": "none"}),
]


def _strip(rows):
    return [{k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in r.items()
             if "seconds" not in k and k != "exploration_time"} for r in rows]


def _pair(config, seeds, runner=run_batch, **kwargs):
    fused = runner(config, seeds, **kwargs)
    plain = runner(ExperimentConfig(**{**config.__dict__,
                                       "options": ModelOptions(**{**config.options.__dict__, "fused": False})}),
                   seeds, **kwargs)
    return _strip(fused), _strip(plain)


@pytest.mark.parametrize("selector,params", CASES, ids=[f"{s}-{'-'.join(p.values()) or 'default'}" for s, p in CASES])
def test_fused_runs_equal_numpy_runs(selector, params):
    params = dict(params)
    partitioner = params.pop("partitioner", "voronoi")
    for agents, prob in ((1, 0.85), (3, 0.15), (6, 0.85), (5, 0.15)):
        config = ExperimentConfig(selector=selector, agents=agents, size=15, obstacle_prob=prob,
                                  partitioner=partitioner, selector_params=params)
        fused, plain = _pair(config, [3, 11, 12])
        assert fused == plain, (selector, params, agents, prob)


@pytest.mark.parametrize("size,agents,prob,seeds", [(11, 1, 0.15, [25, 32]), (13, 2, 0.5, [36])])
def test_hedac_whole_runs_where_its_cone_holds_sources_and_walls_of_its_own(size, agents, prob, seeds):
    # hedac's kernel form computes the full field, when the ball leaves the decision open, on the
    # cone alone and counts S (every cell of the grid but the unknown ones in the region and not
    # blocked) only when a source lies in the cone; in these runs a decision turns on S's exact
    # value (counting only the region's known cells changes each of them)
    config = ExperimentConfig(selector="hedac", agents=agents, size=size, obstacle_prob=prob)
    fused, plain = _pair(config, seeds)
    assert fused == plain


def test_fused_on_a_real_map_with_a_start_quirk_off():
    spec = load_map(str(ROOT / "examples" / "maps" / "warehouse.map"))
    for selector in ("cu-lvp", "cu-bso", "cu-mnm", "hedac"):
        config = ExperimentConfig(selector=selector, agents=4, options=ModelOptions(start_reselect=False))
        fused, plain = _pair(config, [0, 1], runner=lambda c, s: run_map(c, spec, s))
        assert fused == plain, selector


def test_a_subclass_with_its_own_scoring_is_not_fused(registry):
    from mazex.kernels.protocol import form_if_unchanged

    lvp_cls = type(registry.create("selector", "cu-lvp"))

    class Mine(lvp_cls):
        def select(self, ctx):
            return super().select(ctx)

    form = lvp_cls().kernel_form()
    assert form is not None and form.scalars() == {"lambda": 0.2} and form.tie_order() == "set"
    assert Mine().kernel_form() is None
    assert form_if_unchanged(Mine(), lvp_cls, ("select",), type(form)) is None


def test_engine_uses_the_fused_path_only_when_asked(registry):
    from mazex.core.engine import Engine

    truth = np.ones((1, 7, 7), dtype=np.int8)
    truth[0, 1:6, 1:6] = 0
    starts = np.array([[[1, 1], [5, 5]]], dtype=np.int32)
    parts = (registry.create("partitioner", "voronoi"), registry.create("comm", "broadcast"))
    fused = Engine(truth, starts, registry.create("selector", "cu-lvp"), *parts)
    assert fused._fused is not None
    plain = Engine(truth, starts, registry.create("selector", "cu-lvp"), *parts, ModelOptions(fused=False))
    assert plain._fused is None
    hedac = Engine(truth, starts, registry.create("selector", "hedac"), *parts)
    assert hedac._fused is None
    a, b = fused.run(), plain.run()
    assert np.array_equal(a.goal, b.goal) and np.array_equal(a.known, b.known)
    assert a.rounds.tolist() == b.rounds.tolist()


def test_fused_steps_need_the_builtin_broadcast_and_no_step_hook(registry):
    from mazex.core.engine import Engine

    truth = np.ones((1, 9, 9), dtype=np.int8)
    truth[0, 1:8, 1:8] = 0
    starts = np.array([[[1, 1], [7, 7], [1, 7]]], dtype=np.int32)
    comm = registry.create("comm", "broadcast")

    class Quiet(type(comm)):
        def exchange(self, known, pos, active):
            return np.zeros(len(active), dtype=np.int64)

    part = registry.create("partitioner", "voronoi")
    fused = Engine(truth, starts, registry.create("selector", "nf"), part, comm)
    assert fused._steps is not None
    assert Engine(truth, starts, registry.create("selector", "nf"), part, Quiet())._steps is None
    # a step hook sees every agent step, so the engine then steps agent by agent: same run
    stepped = Engine(truth, starts, registry.create("selector", "nf"), registry.create("partitioner", "voronoi"),
                     registry.create("comm", "broadcast"))
    calls = []
    a = fused.run()
    b = stepped.run(on_step=lambda eng, i, ok: calls.append(i))
    assert calls[:3] == [0, 1, 2] and len(calls) == 3 * int(b.rounds[0])
    for name in ("known", "central", "pos", "goal", "steps_off", "moves", "comm_bits", "rounds"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_kernel_set_order_matches_cpython_sets():
    """The in-kernel tie ranks rebuild CPython's set iteration order (tuple hash, probing,
    resizing); checked against the interpreter's own ``list(set(...))`` on many regions."""
    from mazex.core.api import set_order_rank
    from mazex.kernels.frame import set_ranks

    rng = np.random.default_rng(7)
    for shape in ((31, 31), (5, 9), (51, 17), (1, 1), (64, 3)):
        regions = rng.random((12,) + shape) < rng.random((12, 1, 1))
        regions[0] = True
        regions[1] = False
        got = set_ranks(regions)
        for reg, rank in zip(regions, got):
            assert np.array_equal(rank, set_order_rank(reg)), shape


def test_whole_runs_in_one_launch_only_for_builtin_models(registry):
    from mazex.core.engine import Engine

    truth = np.ones((1, 9, 9), dtype=np.int8)
    truth[0, 1:8, 1:8] = 0
    starts = np.array([[[1, 1], [7, 7]]], dtype=np.int32)

    def engine(selector="cu-lvp", partitioner="voronoi", **options):
        return Engine(truth, starts, registry.create("selector", selector),
                      registry.create("partitioner", partitioner), registry.create("comm", "broadcast"),
                      ModelOptions(**options))

    assert engine()._loop is not None and engine(partitioner="none")._loop is not None
    assert engine(fused=False)._loop is None and engine("hedac", fused=False)._loop is None
    assert engine("hedac")._loop is not None and engine("hedac", revisit_limit=None)._loop is not None
    loop, hooked = engine(), engine()
    rounds = []
    a = loop.run()
    b = hooked.run(on_round=lambda eng: rounds.append(int(eng.s.rounds[0])))
    assert rounds == list(range(int(b.rounds[0]) + 1))  # a round hook sees every round
    for name in ("known", "central", "pos", "goal", "region", "moves", "comm_bits", "rounds"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert [list(c) for c in a.coverage] == [list(c) for c in b.coverage]


def test_hedac_whole_runs_only_for_its_own_step_and_grids_that_fit(registry, monkeypatch):
    from mazex.core.engine import Engine
    from mazex.plugins.hedac import kernel as hedac_kernel

    hedac_cls = type(registry.create("selector", "hedac"))

    class Mine(hedac_cls):
        def next_cells(self, ctx):
            return super().next_cells(ctx)

    assert hedac_cls().kernel_form().scalars() == {"alpha": 10.0, "iterations": 100,
                                                   "anti_collision": True}
    assert Mine().kernel_form() is None
    truth = np.ones((2, 9, 9), dtype=np.int8)
    truth[:, 1:8, 1:8] = 0
    truth[1, 4, 2:7] = 1
    starts = np.array([[[1, 1], [7, 7]], [[1, 7], [7, 1]]], dtype=np.int32)

    def engine(selector):
        return Engine(truth, starts, selector, registry.create("partitioner", "voronoi"),
                      registry.create("comm", "broadcast"))

    whole, own = engine(hedac_cls()), engine(Mine())
    assert whole._loop is not None and own._loop is None
    monkeypatch.setattr(hedac_kernel, "HEAT_SLOTS", (9 * 9,))  # too small a scratch part: step by step
    assert engine(hedac_cls())._loop is None
    a, b = whole.run(), own.run()
    for name in ("known", "central", "pos", "region", "steps_off", "moves", "comm_bits", "rounds",
                 "idle_rounds", "completed"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert np.array_equal(np.array(a.coverage), np.array(b.coverage), equal_nan=True)
