"""Engine invariants, usable by any selector's tests (and by plugin authors)."""

import numpy as np

from mazex.core import ExperimentConfig, run_batch


class InvariantChecker:
    """Checks, after every agent step and round, the invariants of SPEC sections 4-7."""

    def __init__(self):
        self.prev_cov = None
        self.rounds_seen = 0

    def on_step(self, engine, i, moved):
        s = engine.s
        pos = s.pos
        B, A = pos.shape[:2]
        flat = pos[:, :, 0] * engine.W + pos[:, :, 1]
        for b in range(B):
            assert len(set(flat[b].tolist())) == A, "two agents on one cell"
        assert (s.truth[np.arange(B)[:, None], pos[:, :, 0], pos[:, :, 1]] == 0).all(), "agent on a wall"
        k = s.known
        # a known map never contradicts the truth (agent marks are free cells)
        as_map = np.where(k == 2, 0, k)
        truth = np.broadcast_to(s.truth[:, None], k.shape)
        assert ((as_map == -1) | (as_map == truth)).all(), "known map contradicts the truth"
        c = np.where(s.central == 2, 0, s.central)
        assert ((c == -1) | (c == s.truth)).all(), "central map contradicts the truth"

    def on_round(self, engine):
        cov = (engine.s.central != -1).reshape(engine.B, -1).sum(axis=1)
        if self.prev_cov is not None:
            assert (cov >= self.prev_cov).all(), "central coverage decreased"
        self.prev_cov = cov
        self.rounds_seen += 1


def check_runs(selector, agents=(1, 3, 6), probs=(0.85, 0.15), size=15, seeds=range(6), params=None):
    rows = []
    for a in agents:
        for p in probs:
            chk = InvariantChecker()
            cfg = ExperimentConfig(selector=selector, agents=a, size=size, obstacle_prob=p,
                                   selector_params=params or {})
            res = run_batch(cfg, list(seeds), on_step=chk.on_step, on_round=chk.on_round)
            assert chk.rounds_seen == max(r["rounds"] for r in res) + 1
            for r in res:
                assert r["completed"], (selector, a, p, r["seed"])
                assert r["map_quality"] == 1.0
                assert r["exploration_cost"] == sum(r["agent_distance"])
                assert r["rounds"] >= 1 and r["rounds_to_99"] <= r["rounds"]
                assert len(r["coverage_curve"]) == r["rounds"]
                assert all(x <= y for x, y in zip(r["coverage_curve"], r["coverage_curve"][1:]))
                assert r["coverage_curve"][-1] == 1.0
                if a == 1:
                    assert r["comm_cost_bits"] == 0
            rows.extend(res)
    return rows


def strip_timing(row):
    return {k: v for k, v in row.items() if k not in ("compute_seconds", "exploration_time")}


def check_batch_independence(selector, agents=4, p=0.85, size=15, params=None):
    cfg = ExperimentConfig(selector=selector, agents=agents, size=size, obstacle_prob=p,
                           selector_params=params or {})
    alone = [strip_timing(run_batch(cfg, [s])[0]) for s in (11, 12, 13)]
    together = [strip_timing(r) for r in run_batch(cfg, [99, 11, 5, 12, 13, 7])]
    assert [together[1], together[3], together[4]] == alone
    again = [strip_timing(r) for r in run_batch(cfg, [99, 11, 5, 12, 13, 7])]
    assert again == together
