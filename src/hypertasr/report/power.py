"""Confidence intervals over training runs and the power calculation behind the claims.

The unit of replication is a training run: its success averaged over its eval seeds and the
tasks.  Its variance across runs has two parts,

    Var(run) = sigma_train^2 + sigma_eval^2,

the training randomness (seed, data order, initialisation) and the binomial noise of the finite
eval episodes (``Results.run_eval_variance``; it shrinks as 1 / episodes).  A claim compares two
variants' run means, so its 95% CI half-width with n runs per arm is

    t_{0.975, df} * sqrt(Var_a / n + Var_b / n),   df from Welch's formula.

From the observed variances this module projects the half-width for other numbers of runs and of
episodes, and the runs per arm that bring it under a target: the calculation that says whether a
claim can be resolved at this scale, and whether more runs or more episodes is the lever.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

CI_LEVEL = 0.95
"""Two-sided level of the intervals the report shows (the issue's 95%)."""


def t_halfwidth(var_a: float, n_a: int, var_b: float, n_b: int, level: float = CI_LEVEL) -> float:
    """Half-width of the Welch ``level`` interval of mean(a) - mean(b); NaN below 2 per arm."""
    if n_a < 2 or n_b < 2:
        return float("nan")
    va, vb = var_a / n_a, var_b / n_b
    se = math.sqrt(va + vb)
    if se == 0:
        return 0.0
    df = (va + vb) ** 2 / (va ** 2 / (n_a - 1) + vb ** 2 / (n_b - 1))
    return float(stats.t.ppf(0.5 + level / 2, df)) * se


def mean_halfwidth(x: np.ndarray, level: float = CI_LEVEL) -> float:
    """Half-width of the t interval of mean(x); NaN below 2 values."""
    n = len(x)
    if n < 2:
        return float("nan")
    return float(stats.t.ppf(0.5 + level / 2, n - 1)) * float(np.std(x, ddof=1)) / math.sqrt(n)


@dataclass(frozen=True)
class Arm:
    """One variant's runs: n, the variance of the run means across runs, and the part of it the
    eval episodes add (mean over runs of each run's binomial variance)."""

    n: int
    var: float
    """Sample variance (ddof=1) of the run means; NaN with one run."""
    eval_var: float

    @classmethod
    def of(cls, run_means: np.ndarray, run_eval_vars: np.ndarray) -> Arm:
        n = len(run_means)
        var = float(np.var(run_means, ddof=1)) if n > 1 else float("nan")
        return cls(n, var, float(np.mean(run_eval_vars)) if n else float("nan"))

    @property
    def train_var(self) -> float:
        """sigma_train^2 = Var(run) - sigma_eval^2, floored at 0 (NaN with one run)."""
        return max(self.var - self.eval_var, 0.0) if self.var == self.var else float("nan")

    def var_at(self, episode_factor: float) -> float:
        """Var(run) with ``episode_factor`` times the episodes per (task, eval seed)."""
        return self.train_var + self.eval_var / episode_factor


@dataclass(frozen=True)
class Power:
    treatment: Arm
    control: Arm
    half_width: float
    """The 95% CI half-width of the difference now (NaN when an arm has one run)."""
    runs_needed: int | None
    """Runs per arm for a half-width <= target at the current episodes (None: unknown variance,
    or more than ``max_runs``)."""
    runs_needed_no_eval_noise: int | None
    """The same with the eval noise gone (infinitely many episodes): the floor more episodes
    cannot lower."""
    power_paper: float
    """Power of the one-sided test at alpha to detect the paper's effect with the current runs
    (NaN when unknown)."""

    def projected(self, n: int, episode_factor: float = 1.0) -> float:
        """Half-width with ``n`` runs per arm and ``episode_factor`` times the episodes."""
        return t_halfwidth(self.treatment.var_at(episode_factor), n, self.control.var_at(episode_factor), n)


def runs_for(treatment: Arm, control: Arm, target: float, episode_factor: float = math.inf,
             max_runs: int = 1000) -> int | None:
    """Smallest n runs per arm whose projected half-width is <= ``target``."""
    if treatment.var != treatment.var or control.var != control.var:
        return None
    ef = episode_factor
    va = treatment.train_var + (0.0 if math.isinf(ef) else treatment.eval_var / ef)
    vb = control.train_var + (0.0 if math.isinf(ef) else control.eval_var / ef)
    for n in range(2, max_runs + 1):
        if t_halfwidth(va, n, vb, n) <= target:
            return n
    return None


def power_one_sided(effect: float, treatment: Arm, control: Arm, alpha: float) -> float:
    """Power of the one-sided Welch test at ``alpha`` for a true difference ``effect`` > 0, with the
    arms' observed variances and run counts (noncentral t)."""
    if treatment.n < 2 or control.n < 2 or treatment.var != treatment.var or control.var != control.var:
        return float("nan")
    va, vb = treatment.var / treatment.n, control.var / control.n
    se = math.sqrt(va + vb)
    if se == 0:
        return 1.0 if effect > 0 else 0.0
    df = (va + vb) ** 2 / (va ** 2 / (treatment.n - 1) + vb ** 2 / (control.n - 1))
    crit = float(stats.t.ppf(1 - alpha, df))
    return float(stats.nct.sf(crit, df, effect / se))


def power(treatment: Arm, control: Arm, target: float, alpha: float, paper_effect: float | None) -> Power:
    """The claim's power record (effects and target in the metric's unit, e.g. success in [0, 1])."""
    hw = t_halfwidth(treatment.var, treatment.n, control.var, control.n)
    pp = (power_one_sided(abs(paper_effect), treatment, control, alpha)
          if paper_effect is not None and paper_effect != 0 else float("nan"))
    return Power(treatment, control, hw, runs_for(treatment, control, target, 1.0),
                 runs_for(treatment, control, target), pp)
