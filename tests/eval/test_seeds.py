"""Episode seed derivation: stable, distinct within a task, disjoint from demo seeds."""

import re

import pytest

from hypertasr.config import DemoParams, EvalParams, ParamsError, from_dict
from hypertasr.eval.seeds import EPISODES_PER_SEED, SEEDS_LIMIT, episode_seed, max_episode_seed
from hypertasr.sim.registry import TASK_NAMES


def test_hard_coded_values():
    # Changing these changes every eval episode: only on purpose, with the golden hashes.
    assert episode_seed(0, "pick_cube", 0) == 652
    assert episode_seed(0, "pick_cube", 1) == 653
    assert episode_seed(1, "stack_cube", 0) == 1254
    assert episode_seed(4, "pull_cube_tool", 24) == 4353
    assert episode_seed(0, "place_cube", 999) == 691  # wraps inside eval seed 0's block


def test_distinct_per_task_and_below_demo_seeds():
    seeds = range(5)
    for task in TASK_NAMES:
        got = [episode_seed(s, task, e) for s in seeds for e in range(EPISODES_PER_SEED)]
        assert len(set(got)) == len(got), task
        assert max(got) <= max_episode_seed(list(seeds), EPISODES_PER_SEED) < 1_000_000
    top = [episode_seed(SEEDS_LIMIT - 1, t, e) for t in TASK_NAMES for e in (0, 500, 999)]
    assert max(top) < 1_000_000 <= DemoParams().seed_start
    assert len({episode_seed(0, t, 0) for t in TASK_NAMES}) == len(TASK_NAMES)  # tasks start apart


@pytest.mark.parametrize("bad", [(-1, 0), (SEEDS_LIMIT, 0), (0, EPISODES_PER_SEED)])
def test_out_of_range(bad):
    with pytest.raises(ValueError):
        episode_seed(bad[0], "pick_cube", bad[1])


@pytest.mark.parametrize("data, key", [
    ({"seeds": [0, 10_000_000]}, "eval.seeds[1]"),
    ({"seeds": [1, 1]}, "eval.seeds"),
    ({"seeds": []}, "eval.seeds"),
    ({"episodes_per_task": 0}, "eval.episodes_per_task"),
    ({"max_keyposes": 0}, "eval.max_keyposes"),
    ({"workers": 0}, "eval.workers"),
    ({"episode": 3}, "eval.episode"),
])
def test_bad_eval_params_name_the_key(data, key):
    with pytest.raises(ParamsError, match=re.escape(f"'{key}'")):
        from_dict(EvalParams, data, "eval")
