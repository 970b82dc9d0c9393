"""Demo acceptance: the planner-detour rule of ``record_demos``."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from hypertasr.config import DemoParams
from hypertasr.data import demos
from hypertasr.data.demos import longest_move, record_demos
from hypertasr.sim.solvers import PlannerTarget, SolveResult


def _targets(*steps: int) -> list[PlannerTarget]:
    return [PlannerTarget(kind="move", step=s) for s in steps]


def test_longest_move_counts_from_the_start_and_between_calls():
    assert longest_move(_targets(33, 56, 62, 113, 161, 935, 1004)) == 774
    assert longest_move(_targets(80, 90)) == 80  # the first call, from step 0
    assert longest_move([]) == 0


class _Env:
    """What record_demos touches of a RecordEpisode env."""

    def __init__(self) -> None:
        self.unwrapped = SimpleNamespace(variation_index=0, instruction="pick up the red cube")
        self.saved: list[bool] = []

    def flush_trajectory(self, save: bool = True) -> None:
        self.saved.append(save)


@pytest.mark.parametrize("limit, kept", [(200, [1, 3]), (0, [1, 2, 3])])
def test_a_detour_seed_is_skipped_with_its_reason(monkeypatch, limit, kept):
    moves = {1: _targets(30, 60), 2: _targets(30, 400), 3: _targets(20, 50), 4: _targets(10, 20)}
    monkeypatch.setattr(demos, "run_solver",
                        lambda env, task, seed: SolveResult(True, moves[seed][-1].step, moves[seed]))
    env = _Env()
    params = DemoParams(per_task=len(kept), seed_start=1, max_attempts=4, max_move_steps=limit)
    episodes, skipped = record_demos(env, "pick_cube", params)
    assert [e["seed"] for e in episodes] == kept
    if limit:
        assert skipped == [{"seed": 2, "reason": "planner detour: a move of 370 steps (demos.max_move_steps: 200)"}]
        assert env.saved == [True, False, True]  # the detour's recording is discarded
    else:
        assert skipped == []
