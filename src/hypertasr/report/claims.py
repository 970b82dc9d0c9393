"""The paper's claims, checked against our numbers across training runs.

Unit of replication: one training run (``<variant>-<seed>``), its success rate averaged over its
eval seeds and the tasks; n is the number of runs of each variant.  Eval seeds of one run share
its training randomness, so they are not independent replicates of the variant: pooling them
would speak about that one trained model, not about training the variant.  A variant with one
run cannot be tested (inconclusive); :mod:`hypertasr.report.power` says how many runs would do.

Directional claims ("A improves on B", effect = mean(A) - mean(B) in the claimed direction):

- **supported**: a one-sided Welch t-test rejects "no effect" (p < alpha);
- **contradicted**: a one-sided Welch t-test rejects "no effect" in the opposite direction
  (p < alpha): the data show the opposite of the claim (e.g. HyperTASR lowers the success);
- **not supported**: otherwise, when a one-sided Welch t-test rejects "effect >= min_effect"
  (p < alpha): the data rule out an improvement as large as ``min_effect``;
- **inconclusive**: none of these, or fewer than 2 replicates on a side.

Equivalence claims ("A is roughly equal to B", margin m): TOST, two one-sided Welch tests.

- **supported**: both reject (|difference| < m, p = max of the two < alpha);
- **not supported**: a one-sided test rejects "|difference| <= m" in one direction (the
  difference is significantly outside the margin);
- **inconclusive**: otherwise.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from scipy import stats

from hypertasr.report.paper import paper_avg
from hypertasr.report.power import CI_LEVEL, Arm, Power, power
from hypertasr.report.results import Results

VERDICTS = ("supported", "contradicted", "not supported", "inconclusive")
"""Every verdict a claim can get, in the order the report counts them."""


@dataclass(frozen=True)
class Claim:
    id: str
    text: str
    treatment: str
    """The variant the claim is about (HyperTASR, the ablation ...)."""
    control: str
    """The variant it is compared with."""
    kind: str
    """'greater' (treatment > control), 'less' (treatment < control) or 'equivalent'."""
    metric: str = "success"
    """'success' (rate in [0, 1]) or 'length' (keyposes)."""
    paper_table: str = "table3"
    """paper_numbers.yaml table the paper's effect is read from."""


@dataclass(frozen=True)
class Verdict:
    claim: Claim
    n_treatment: int
    n_control: int
    mean_treatment: float
    mean_control: float
    diff: float
    """mean(treatment) - mean(control), in the metric's unit."""
    hedges_g: float
    p: float
    """p-value of the test that decides 'supported' (nan when untestable)."""
    p_against: float
    """p-value of the test that decides 'not supported'."""
    p_opposite: float
    """One-sided p-value of 'no effect' against the opposite of the claim (decides 'contradicted';
    nan for equivalence claims and when untestable)."""
    ci: tuple[float, float]
    """Welch 95% (``CI_LEVEL``) two-sided confidence interval of the difference."""
    verdict: str
    paper_diff: float | None
    """The same difference in the paper's RLBench numbers (percent points or keyposes)."""
    power: Power | None = None
    """For success claims: the variance decomposition, projected runs and power."""


def default_claims() -> list[Claim]:
    """Claims 1-7 of the issue (3 and 4 checked in both paradigms, 7 in both)."""
    return [
        Claim("1", "HyperTASR improves GNFactor", "gnfactor_hypertasr", "gnfactor", "greater"),
        Claim("2", "HyperTASR improves 3D Diffuser Actor", "3dda_hypertasr", "3dda", "greater"),
        Claim("3v", "Conditioning on tau only is worse than on tau and psi (voxel)", "gnfactor_hypertasr_tau",
              "gnfactor_hypertasr", "less"),
        Claim("3p", "Conditioning on tau only is worse than on tau and psi (point cloud)", "3dda_hypertasr_tau",
              "3dda_hypertasr", "less", paper_table="table10"),
        Claim("4v", "Generating theta and omega is worse than theta alone (voxel)",
              "gnfactor_hypertasr_theta_omega", "gnfactor_hypertasr", "less"),
        Claim("4p", "Generating theta and omega is worse than theta alone (point cloud)",
              "3dda_hypertasr_theta_omega", "3dda_hypertasr", "less", paper_table="table10"),
        Claim("5", "Adding feature distillation to HyperTASR hurts", "gnfactor_hypertasr_distill",
              "gnfactor_hypertasr", "less"),
        Claim("6", "Task awareness by cross-attention is roughly equal to the baseline", "3dda_transformer",
              "3dda", "equivalent"),
        Claim("7v", "HyperTASR shortens episodes (GNFactor)", "gnfactor_hypertasr", "gnfactor", "less",
              metric="length", paper_table="table11"),
        Claim("7p", "HyperTASR shortens episodes (3D Diffuser Actor)", "3dda_hypertasr", "3dda", "less",
              metric="length", paper_table="table11"),
    ]


def _welch(a: np.ndarray, b: np.ndarray) -> tuple[float, float, float]:
    """mean(a) - mean(b), its standard error and Welch's degrees of freedom."""
    va, vb = a.var(ddof=1) / len(a), b.var(ddof=1) / len(b)
    se = math.sqrt(va + vb)
    diff = float(a.mean() - b.mean())
    if se == 0:
        return diff, 0.0, float(len(a) + len(b) - 2)
    df = (va + vb) ** 2 / (va ** 2 / (len(a) - 1) + vb ** 2 / (len(b) - 1))
    return diff, se, df


def p_greater(diff: float, se: float, df: float, shift: float = 0.0) -> float:
    """One-sided p of H0: difference <= shift against difference > shift."""
    if se == 0:
        return 0.0 if diff > shift else 1.0
    return float(stats.t.sf((diff - shift) / se, df))


def hedges_g(a: np.ndarray, b: np.ndarray) -> float:
    na, nb = len(a), len(b)
    pooled = math.sqrt(((na - 1) * a.var(ddof=1) + (nb - 1) * b.var(ddof=1)) / (na + nb - 2))
    if pooled == 0:
        return 0.0 if a.mean() == b.mean() else math.copysign(math.inf, a.mean() - b.mean())
    return float((a.mean() - b.mean()) / pooled * (1 - 3 / (4 * (na + nb) - 9)))


def check_claim(claim: Claim, samples: Callable[[str], np.ndarray], alpha: float, min_effect: float,
                margin: float) -> Verdict:
    """``samples(variant)`` gives the replicates (success in [0, 1] or length in keyposes).  For length,
    ``min_effect`` is read in keyposes (``min_effect * 10``: 5 points of success ~ 0.5 keyposes)."""
    a, b = samples(claim.treatment), samples(claim.control)
    m_eff = min_effect if claim.metric == "success" else min_effect * 10
    paper_t, paper_c = paper_avg(claim.paper_table, claim.treatment), paper_avg(claim.paper_table, claim.control)
    paper_diff = None if paper_t is None or paper_c is None else round(paper_t - paper_c, 2)
    nan = float("nan")
    if len(a) < 2 or len(b) < 2:
        return Verdict(claim, len(a), len(b), float(a.mean()), float(b.mean()), float(a.mean() - b.mean()), nan,
                       nan, nan, nan, (nan, nan), "inconclusive", paper_diff)
    diff, se, df = _welch(a, b)
    half = float(stats.t.ppf(0.5 + CI_LEVEL / 2, df)) * se if se > 0 else 0.0
    ci = (diff - half, diff + half)
    if claim.kind == "equivalent":
        p_low = p_greater(diff, se, df, -margin)           # H0: diff <= -m
        p_high = p_greater(-diff, se, df, -margin)         # H0: diff >= m
        p = max(p_low, p_high)
        p_against = min(p_greater(diff, se, df, margin), p_greater(-diff, se, df, margin))
        p_opposite = nan
    else:
        sign = 1.0 if claim.kind == "greater" else -1.0
        p = p_greater(sign * diff, se, df)
        p_against = p_greater(-sign * diff, se, df, -m_eff)  # H0: effect >= min_effect
        p_opposite = p_greater(-sign * diff, se, df)  # H0: effect >= 0
    if p < alpha:
        verdict = "supported"
    elif p_opposite < alpha:
        verdict = "contradicted"
    elif p_against < alpha:
        verdict = "not supported"
    else:
        verdict = "inconclusive"
    return Verdict(claim, len(a), len(b), float(a.mean()), float(b.mean()), diff, hedges_g(a, b), p, p_against,
                   p_opposite, ci, verdict, paper_diff)


def check_claims(r: Results, alpha: float, min_effect: float, margin: float, target: float = 0.05,
                 claims: list[Claim] | None = None) -> list[Verdict]:
    """Every claim whose two variants were trained and evaluated; success claims carry their power
    record (``target``: the CI half-width to reach, in success rate)."""
    out = []
    for c in claims if claims is not None else default_claims():
        if not (r.has_eval(c.treatment) and r.has_eval(c.control)):
            continue
        samples = r.run_success if c.metric == "success" else r.run_lengths
        v = check_claim(c, samples, alpha, min_effect, margin)
        if c.metric == "success":
            arms = [Arm.of(r.run_success(x), r.run_eval_variance(x)) for x in (c.treatment, c.control)]
            # The power to detect the paper's effect in the claimed direction (none for equivalence,
            # or where the paper's own difference points the other way).
            sign = {"greater": 1.0, "less": -1.0}.get(c.kind, 0.0)
            paper = None if v.paper_diff is None or sign * v.paper_diff <= 0 else abs(v.paper_diff) / 100
            v = replace(v, power=power(*arms, target, alpha, paper))
        out.append(v)
    return out


def criteria_text(alpha: float, min_effect: float, margin: float) -> str:
    return (f"Tests across seeds, alpha = {alpha}. Directional claims: supported when a one-sided Welch t-test "
            f"rejects 'no effect'; contradicted when a one-sided Welch t-test rejects 'no effect' in the "
            f"opposite direction, i.e. the data show the opposite of the claim; otherwise not supported when a "
            f"one-sided Welch t-test rejects 'effect >= {100 * min_effect:.0f} points' (for episode length: >= "
            f"{10 * min_effect:.1f} keyposes), i.e. the data rule out an effect that large; otherwise inconclusive. Claim 6 (equivalence): TOST with margin "
            f"±{100 * margin:.0f} points: supported when both one-sided tests reject; not supported when the "
            f"difference is significantly outside the margin; otherwise inconclusive. Unit of replication: one "
            f"training run's success (or mean episode length), averaged over its eval seeds and the tasks; n "
            f"counts runs, and a variant with one run cannot be tested. Effect size: difference of means and "
            f"Hedges' g; CI: Welch {100 * CI_LEVEL:.0f}% two-sided interval.")
