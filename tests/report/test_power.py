"""The power calculation: intervals, runs needed, power and the variance split (hypertasr.report.power)."""

import math

import numpy as np
import pytest
from scipy import stats

from hypertasr.report.power import (
    Arm,
    mean_halfwidth,
    power,
    power_one_sided,
    runs_for,
    t_halfwidth,
)


def test_equal_arms_halfwidth_is_the_pooled_t_interval():
    v, n = 0.01, 4
    assert t_halfwidth(v, n, v, n) == pytest.approx(stats.t.ppf(0.975, 2 * n - 2) * math.sqrt(2 * v / n))
    assert math.isnan(t_halfwidth(v, 1, v, 3))
    x = np.array([0.1, 0.3, 0.2])
    assert mean_halfwidth(x) == pytest.approx(stats.t.ppf(0.975, 2) * np.std(x, ddof=1) / math.sqrt(3))


def test_runs_for_is_the_smallest_n_reaching_the_target():
    a = Arm(3, 0.01, 0.004)
    n = runs_for(a, a, 0.05, episode_factor=1.0)
    assert n is not None and n > 3
    assert t_halfwidth(a.var_at(1.0), n, a.var_at(1.0), n) <= 0.05 < t_halfwidth(a.var_at(1.0), n - 1, a.var_at(1.0),
                                                                                   n - 1)
    # without eval noise only the training part is left: fewer runs
    assert runs_for(a, a, 0.05) < n
    assert runs_for(Arm(1, float("nan"), 0.004), a, 0.05) is None


def test_train_variance_is_what_the_eval_noise_leaves():
    assert Arm(3, 0.01, 0.004).train_var == pytest.approx(0.006)
    assert Arm(3, 0.002, 0.004).train_var == 0.0  # floored
    assert Arm(3, 0.01, 0.004).var_at(4.0) == pytest.approx(0.006 + 0.001)


def test_power_matches_simulation():
    """The noncentral-t power of the one-sided Welch test against the rejection rate of simulated
    experiments with the same variances (seeded; 4000 experiments, tolerance 3 binomial SDs)."""
    n, sd, effect, alpha = 5, 0.08, 0.10, 0.05
    arm = Arm(n, sd ** 2, 0.0)
    predicted = power_one_sided(effect, arm, arm, alpha)
    rng = np.random.default_rng(0)
    hits = 0
    trials = 4000
    for _ in range(trials):
        a, b = rng.normal(effect, sd, n), rng.normal(0.0, sd, n)
        hits += stats.ttest_ind(a, b, equal_var=False, alternative="greater").pvalue < alpha
    assert abs(hits / trials - predicted) < 3 * math.sqrt(predicted * (1 - predicted) / trials)
    assert power_one_sided(2 * effect, arm, arm, alpha) > predicted


def test_variance_split_recovers_the_training_spread():
    """Simulated runs: a training effect (SD 0.06) plus binomial episodes; the split's training
    part comes out near 0.06 and its eval part near the binomial variance."""
    rng = np.random.default_rng(1)
    runs, tasks, episodes = 400, 10, 15
    difficulty = rng.normal(0, 0.1, tasks)  # per task, the same for every run
    means, evs = [], []
    for _ in range(runs):
        p = np.clip(0.5 + rng.normal(0, 0.06) + difficulty, 0.02, 0.98)
        rate = rng.binomial(episodes, p) / episodes
        means.append(rate.mean())
        evs.append(float(np.sum(rate * (1 - rate) / episodes)) / tasks ** 2)
    arm = Arm.of(np.array(means), np.array(evs))
    assert math.sqrt(arm.train_var) == pytest.approx(0.06, abs=0.008)
    assert arm.eval_var == pytest.approx(0.25 / episodes / tasks, rel=0.15)


def test_power_record_for_a_claim():
    t, c = Arm(3, 0.01, 0.004), Arm(3, 0.012, 0.005)
    pw = power(t, c, 0.05, 0.05, 0.093)
    assert pw.half_width == pytest.approx(t_halfwidth(0.01, 3, 0.012, 3))
    assert pw.runs_needed >= pw.runs_needed_no_eval_noise
    assert 0 < pw.power_paper < 1
    assert pw.projected(10, 4.0) < pw.projected(3, 1.0)
    assert math.isnan(power(Arm(1, float("nan"), 0.004), c, 0.05, 0.05, 0.093).half_width)


def test_claims_use_the_target_and_the_claimed_direction():
    from report_fixture import fixture_results

    from hypertasr.report.claims import Claim, check_claims

    r = fixture_results()
    loose = {v.claim.id: v for v in check_claims(r, 0.05, 0.05, 0.05, target=0.20)}
    tight = {v.claim.id: v for v in check_claims(r, 0.05, 0.05, 0.05, target=0.05)}
    assert loose["1"].power.runs_needed < tight["1"].power.runs_needed
    assert 0 < tight["1"].power.power_paper < 1
    # the same pair (3 runs each) as an equivalence claim, or claimed the other way round: no power
    # against the paper's difference, which is not an effect in the claimed direction
    pair = ("gnfactor_hypertasr", "gnfactor")
    for kind in ("equivalent", "less"):
        (v,) = check_claims(r, 0.05, 0.05, 0.05, claims=[Claim("x", "", *pair, kind)])
        assert v.paper_diff > 0 and math.isnan(v.power.power_paper), kind
