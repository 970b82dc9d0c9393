"""Aggregation of episode rows, with values worked out by hand."""

import pytest

from hypertasr.eval.metrics import summarise, task_metrics


def row(task, block, success, used, reason=""):
    return dict(task=task, block=block, success=success, keyposes_used=used, failure_reason=reason)


def test_task_metrics_by_hand():
    rows = [row("a", 0, 1, 3), row("a", 0, 0, 25, "keypose limit"), row("a", 1, 1, 5), row("a", 1, 1, 4),
            row("a", 2, 0, 2, "no plan found"), row("a", 2, 0, 1, "no plan found")]
    m = task_metrics(rows, [0, 1, 2])
    assert m["success_per_seed"] == [0.5, 1.0, 0.0]
    assert m["success_mean"] == 0.5
    assert m["success_std"] == 0.5  # sample std (ddof=1) of 0.5, 1, 0
    assert m["length_mean"] == 6.666667  # 40 / 6
    assert m["length_success_mean"] == 4.0
    assert m["episodes"] == 6
    assert m["failures"] == {"keypose limit": 1, "no plan found": 2}


def test_single_seed_and_no_success():
    m = task_metrics([row("a", 7, 0, 3, "pose unreachable")], [7])
    assert m["success_std"] == 0.0 and m["length_success_mean"] is None


def test_summary_is_the_mean_over_tasks():
    rows = [row("a", 0, 1, 2), row("b", 0, 0, 4, "keypose limit")]
    s = summarise(rows, ["a", "b"], [0])
    assert s["success"] == 0.5 and s["length"] == 3.0 and list(s["tasks"]) == ["a", "b"]


def test_a_seed_without_episodes_is_an_error():
    with pytest.raises(ValueError, match="eval seed 1"):
        task_metrics([row("a", 0, 1, 2)], [0, 1])
