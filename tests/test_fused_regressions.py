"""Runs on which a kernel form once parted from its numpy form, kept as regressions.

A cu-bso change (a member's BFS stopped once the cells P and choose read were found, and partial
distances were reused by a later pass) changed 7 of the full study's 8,000 cu-bso runs; the golden
rows and ``tests/test_fused.py`` had not caught it, the full study did. It was reverted. The lazy
member BFS that replaced it (grown only as deep as a choice needs, never cut off and reused) is
checked here too, on runs that take both its early answer and its full count."""

import pytest

from mazex.core import ExperimentConfig, ModelOptions, run_batch

TIMING = ("compute_seconds", "exploration_time")


@pytest.mark.parametrize("agents, obstacle_prob, seed", [(10, 0.85, 3770688733),
                                                         (20, 0.15, 1164342157),
                                                         (15, 0.15, 645740829)])
def test_cu_bso_kernel_form_equals_its_numpy_form_on_the_study_runs_it_once_changed(
        agents, obstacle_prob, seed):
    rows = [run_batch(ExperimentConfig(selector="cu-bso", agents=agents, obstacle_prob=obstacle_prob,
                                       size=30, options=ModelOptions(fused=fused)), [seed])[0]
            for fused in (True, False)]
    fused, numpy = ({k: v for k, v in r.items() if k not in TIMING} for r in rows)
    assert fused == numpy


@pytest.mark.parametrize("agents, obstacle_prob, seeds", [(20, 0.15, range(4)), (10, 0.85, range(4)),
                                                          (2, 0.5, range(4))])
def test_cu_bso_lazy_bfs_equals_the_numpy_form(agents, obstacle_prob, seeds):
    # the kernel form grows each member's BFS only as deep as a choice needs and answers at the
    # first level with a P = 0 candidate; with 20 agents in an open maze many choices have none
    # and take the full count, with 2 agents nearly all answer early: both must equal numpy's
    rows = [run_batch(ExperimentConfig(selector="cu-bso", agents=agents, obstacle_prob=obstacle_prob,
                                       size=30, options=ModelOptions(fused=fused)), list(seeds))
            for fused in (True, False)]
    fused, numpy = ([{k: v for k, v in r.items() if k not in TIMING} for r in rs] for rs in rows)
    assert fused == numpy


def test_hedac_runs_do_not_depend_on_the_grids_run_before_in_the_process():
    # the heat scratch outlives a launch and serves grids of every size; its visit stamps come
    # from one counter, so an entry stamped while it served another grid can never pass for one
    # of this call's (the counter once sat at a grid-dependent entry, which another grid's
    # cells share)
    def rows(size, seeds):
        out = run_batch(ExperimentConfig(selector="hedac", agents=4, size=size, obstacle_prob=0.85),
                        list(seeds))
        return [{k: v for k, v in r.items() if k not in TIMING} for r in out]

    first = rows(30, range(6))
    rows(15, range(40))
    rows(45, range(2))
    assert rows(30, range(6)) == first
