"""The per-run metrics of SPEC section 7."""

from __future__ import annotations

import numpy as np

from mazex.core.api import AGENT, FREE, UNKNOWN, WALL


def _first_round_at(curve: np.ndarray, level: float) -> int | None:
    """The first round (1-based) whose coverage reaches ``level``; ``None``: none does."""
    hits = np.flatnonzero(curve >= level - 1e-12)
    return int(hits[0]) + 1 if hits.size else None


def coverage_rows(state) -> np.ndarray:
    """``state.coverage`` as one ``(rounds, B)`` float array (the batch's curves, one column a
    run)."""
    return np.asarray(state.coverage, dtype=np.float64).reshape(len(state.coverage),
                                                                  len(state.rounds))


def run_metrics(state, b: int, agents: int, time_formula: str = "paper") -> dict:
    """Metrics of run ``b`` of a finished batch ``state`` (:class:`mazex.core.engine.State`):
    :func:`batch_metrics`'s row ``b``."""
    return batch_metrics(state, agents, time_formula, runs=[b])[0]


def batch_metrics(state, agents: int, time_formula: str = "paper", runs=None) -> list[dict]:
    """Metrics of the runs ``runs`` (default: every run) of a finished batch ``state``
    (:class:`mazex.core.engine.State`), one dict a run; the cell counts are taken for the whole
    batch at once.

    Cell counts are over the target area (``state.target``): the interior cells that some agent
    can see, which is the whole interior on generated mazes.

    ``map_quality`` is SPEC 7's ``(known - errors) / cells`` (the paper's ``(M - A(mapError)) / P``)
    with unknown cells read as walls: an unknown free cell is an error and adds nothing to
    ``known``, so a run stopped early with many free cells unknown scores below 0 (1.0 once
    complete).

    :param time_formula: ``"paper"``: ``exploration_time`` = mean agent-step time x rounds (the
        paper's equation); ``"total"``: the run's whole compute time.
    """
    runs = np.arange(len(state.rounds)) if runs is None else np.asarray(runs, dtype=np.intp)
    n = len(runs)
    area = state.target[runs]  # the interior cells that can be seen (all on generated mazes)
    central = state.central[runs]
    cells = area.reshape(n, -1).sum(axis=1)
    known_cells = ((central != UNKNOWN) & area).reshape(n, -1).sum(axis=1)
    as_map = np.where(central == AGENT, FREE, np.where(central == UNKNOWN, WALL, central))
    error_cells = ((as_map != state.truth[runs]) & area).reshape(n, -1).sum(axis=1)
    agent_cells = ((state.known[runs] != UNKNOWN) & area[:, None]).reshape(n, agents, -1).sum(axis=2)
    curves = coverage_rows(state)
    return [_run_row(state, b, agents, time_formula, max(int(cells[j]), 1), int(known_cells[j]),
                     int(error_cells[j]), agent_cells[j], curves[:int(state.rounds[b]), b])
            for j, b in enumerate(runs.tolist())]


def _run_row(state, b: int, agents: int, time_formula: str, interior: int, known: int,
             errors: int, per_agent_known: np.ndarray, run_curve: np.ndarray) -> dict:
    cost = int(state.moves[b].sum())
    rounds = int(state.rounds[b])
    curve = run_curve.tolist()
    step_s = float(state.step_seconds[b])
    mean_step = step_s / (rounds * agents) if rounds else 0.0
    exploration_time = mean_step * rounds if time_formula == "paper" else float(state.total_seconds[b])
    dist = [int(v) for v in state.moves[b]]
    return {
        "rounds": rounds,
        "exploration_cost": cost,
        "exploration_efficiency": known / max(cost, 1),
        "map_quality": (known - errors) / interior,
        "comm_cost_bits": int(state.comm_bits[b]),
        "compute_seconds": float(state.total_seconds[b]),
        "exploration_time": exploration_time,
        "completed": bool(state.completed[b]),
        "coverage": curve[-1] if curve else known / interior,
        "rounds_to_90": _first_round_at(run_curve, 0.9),
        "rounds_to_99": _first_round_at(run_curve, 0.99),
        "agent_distance": dist,
        "distance_balance": (min(dist) / max(dist)) if max(dist) > 0 else 1.0,
        "overlap": (float(per_agent_known.sum()) / known - 1.0) if known else 0.0,
        "coverage_curve": curve,
        "failed_agents": 0 if state.alive is None else int((~state.alive[b]).sum()),
    }
