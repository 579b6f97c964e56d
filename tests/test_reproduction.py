"""benchmarks/reproduction.py: its claim checks count what they say, on hand-made cell means."""

import sys
from pathlib import Path

import pandas as pd
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import reproduction as rep  # noqa: E402

METHODS = list(rep.NAMES)
AGENTS = (1, 2, 4, 6)


def hand_means(worse=None) -> pd.DataFrame:
    """cu-jgr worst on every metric in every cell; ``worse``: (metric, p, agents, method) made
    worse than cu-jgr there."""
    rows = []
    for p in (rep.DENSE, rep.OPEN):
        for a in AGENTS:
            for k, method in enumerate(METHODS):
                bad = 10.0 if method == "cu-jgr" else 1.0 + k / 10
                row = {"selector": method, "size": 30, "obstacle_prob": p, "agents": a,
                       "exploration_time": bad, "compute_seconds": bad, "seconds_per_round": bad,
                       "rounds": bad, "exploration_cost": bad, "exploration_efficiency": 1 / bad,
                       "comm_cost_bits": bad * a}
                if worse and (p, a, method) == worse[1:]:
                    row[worse[0]] = 20.0
                rows.append(row)
    return pd.DataFrame(rows)


def test_worst_check_counts_the_cells():
    m = hand_means()
    c = rep.worst_check(m, "rounds", "cu-jgr", "claim", "what")
    assert c.verdict == "agrees" and c.found.startswith("8 of 8")
    m = hand_means(worse=("rounds", rep.OPEN, 4, "nf"))
    c = rep.worst_check(m, "rounds", "cu-jgr", "claim", "what")
    assert c.verdict == "partly" and c.found.startswith("7 of 8") and "(else NF)" in c.found


def test_composite_checks_and_places():
    comp = rep.composite(hand_means())
    tot = rep.totals(comp)
    assert tot[rep.DENSE][-1][0] == "cu-jgr"  # the worst everywhere scores least
    assert tot[rep.DENSE][0] == ("nf", 6 * 5 * len(AGENTS))  # best on all five metrics in every cell
    assert rep._place(tot[rep.DENSE], "cu-mnm") == "second"
    checks = rep.composite_checks(comp)
    assert checks[0].verdict == "differs" and checks[0].found.startswith("0 of 2")


def test_the_tuning_check_without_a_tuning_is_marked_not_checked(tmp_path):
    check, table = rep.tune_check(None)
    assert check.verdict == "not checked" and table is None
    (tmp_path / "_tune").mkdir()
    pd.DataFrame({"selector": ["cu-lvp[lambda=0.3]", "cu-lvp[lambda=0.2]"], "wins": [3, 1],
                  "losses": [1, 3], "ties": [0, 0], "score": [2, -2], "rank": [1, 2]}).to_csv(
        tmp_path / "_tune" / "copeland.csv", index=False)
    check, _ = rep.tune_check(tmp_path)
    assert check.verdict == "differs" and "best: cu-lvp[lambda=0.3]" in check.found


def test_a_directory_without_the_study_is_one_line_and_exit_2(tmp_path, capsys):
    assert rep.main(["--study", str(tmp_path), "--out", str(tmp_path / "r.md")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and not (tmp_path / "r.md").exists()
