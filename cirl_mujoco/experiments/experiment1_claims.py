"""Experiment 1 against the seed slides: each claim with its verdict, and why regret's F is what it is.

The slides claim (i) "for all measures, for all quantities of RBFs, br outperformed π_E", (ii)
"F > 962, p < .0001" and (iii) a "larger gap with fewer RBFs" for KL and the squared distance.
`claims` gives each a verdict from the analysis `instructive-vs-expert` computes: holds, holds in
part, or does not, and why in numbers. `regret_diagnostics` measures, from the same rows, each
candidate reason for regret's F falling short of the other measures': ties (trials where both
demonstrations lead R to the same policy, so regret is equal, mostly 0), the heavy tail, θ̂ pinned
at the box [−1, 1]^k (the prior's support, which the paper states), and the ANOVA's design.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from scipy import stats

from cirl_mujoco.experiments import factorial_stats

PAPER_F = 962.0  # the slides' "F > 962"
ALPHA = 1e-4  # the slides' "p < .0001"
PINNED = 1e-6  # |θ̂_i| within this of the box's bound counts as pinned
GAP_MEASURES = ("kl", "theta_sq")  # the measures the slides say the gap is larger for with fewer RBFs


def claims(analysis: dict, measures: tuple[str, ...]) -> list[dict]:
    """One row per claim (and per measure for the F claim): claim, verdict, why."""
    rows = []
    cells = [(m, k, e) for m in measures for k, e in analysis[m]["by_count"].items()]
    better = [(m, k) for m, k, e in cells
              if e["gap"]["absolute"] is not None and e["gap"]["absolute"] > 0
              and e["human_p"] is not None and e["human_p"] < ALPHA]
    rows.append({
        "claim": "for all measures, for all quantities of RBFs, br outperformed π_E",
        "verdict": _verdict(len(better), len(cells)),
        "why": f"instructive below expert with per-k p < {ALPHA:g} in {len(better)} of {len(cells)} "
               f"(measure, k) cells" + _missing(cells, better),
    })
    for m in measures:
        pooled = analysis[m]["pooled"]
        f, p = pooled["human_F"], pooled["human_p"]
        per_k = [e["human_F"] for e in analysis[m]["by_count"].values() if e["human_F"] is not None]
        reached = f is not None and f > PAPER_F and p is not None and p < ALPHA
        rows.append({
            "claim": f"F > {PAPER_F:g}, p < .0001 ({m})",
            "verdict": "holds" if reached else "does not",
            "why": f"human effect pooled over k: F = {_g(f)}, p = {_g(p)}; per k F = "
                   f"{_g(min(per_k, default=None))}–{_g(max(per_k, default=None))}",
        })
    for m in GAP_MEASURES:  # a trend across feature counts needs two of them
        if m not in measures or len(analysis[m]["by_count"]) < 2:
            continue
        a = analysis[m]
        slopes = {key: a["gap_trend"][key] for key in ("absolute", "relative")}
        shrinks = [key for key, slope in slopes.items() if slope is not None and slope < 0]
        inter = {key: a["interaction"][key]["interaction_p"] for key in ("absolute", "relative")}
        verdict = "holds" if len(shrinks) == 2 else "holds in part" if shrinks else "does not"
        rows.append({
            "claim": f"an interaction with the number of RBFs, larger gap with fewer RBFs ({m})",
            "verdict": verdict,
            "why": f"gap slope per feature: absolute {_g(slopes['absolute'])} (interaction p = "
                   f"{_g(inter['absolute'])}), relative {_g(slopes['relative'])} (p = {_g(inter['relative'])}); "
                   f"the gap shrinks with k in {' and '.join(shrinks) or 'neither'} terms",
        })
    return rows


def regret_diagnostics(frame: pd.DataFrame) -> dict:
    """Each candidate reason for regret's F, measured on the experiment's rows (one per subject and
    human model, with regret and theta_hat): the F each alternative gives, beside the F as run."""
    paired = frame.pivot(index="subject", columns="human", values="regret")
    diff = paired["expert"] - paired["instructive"]
    tied = diff.abs() <= 1e-12
    untied = frame[~frame["subject"].map(tied)]
    ranked = frame.assign(regret=frame["regret"].rank())
    logged = frame.assign(regret=np.log10(frame["regret"] + _floor(frame["regret"])))
    pinned = {h: float(np.mean(np.abs(np.concatenate(part["theta_hat"].to_list())) >= 1 - PINNED))
              for h, part in frame.groupby("human")}
    return {
        "as_run": factorial_stats.anova(frame, "regret")["human_F"],
        "ties": {
            "tied_subjects": float(tied.mean()),
            "zero_regret": {h: float((part["regret"] == 0).mean()) for h, part in frame.groupby("human")},
            "human_F_untied_only": factorial_stats.anova(untied, "regret")["human_F"]
            if untied["subject"].nunique() >= 2 else None,
        },
        "heavy_tail": {
            "difference_skew": _finite(stats.skew(diff)),
            "difference_kurtosis": _finite(stats.kurtosis(diff)),
            "human_F_on_ranks": factorial_stats.anova(ranked, "regret")["human_F"],
            "human_F_on_log10": factorial_stats.anova(logged, "regret")["human_F"],
        },
        "pinned_at_box": {"share_of_theta_hat_coordinates": pinned},
        "design": _designs(frame, diff),
    }


def _designs(frame: pd.DataFrame, diff: pd.Series) -> dict:
    """The human effect's F under the other designs one might have run: every (subject, human) row
    an independent observation (a between-subjects two-way ANOVA), and one paired comparison over
    all subjects, ignoring k (F = t²)."""
    import statsmodels.api as sm
    from statsmodels.formula.api import ols

    formula = "regret ~ C(human) * C(num_features)" if frame["num_features"].nunique() > 1 else "regret ~ C(human)"
    model = ols(formula, data=frame).fit()
    table = sm.stats.anova_lm(model, typ=2)
    t = stats.ttest_1samp(diff, 0.0).statistic
    return {
        "between_subjects_F": _finite(table.loc["C(human)", "F"]),
        "paired_over_all_k_F": _finite(t * t),
    }


def _finite(value) -> float | None:
    """A statistic as a float, or None where it is undefined (no variance): JSON has no NaN."""
    value = float(value)
    return value if math.isfinite(value) else None


def _floor(values: pd.Series) -> float:
    """Half the least positive value: what log10 adds so that a zero regret has a logarithm."""
    positive = values[values > 0]
    return float(positive.min()) / 2 if len(positive) else 1.0


def _verdict(count: int, total: int) -> str:
    return "holds" if count == total else "holds in part" if count else "does not"


def _missing(cells, better) -> str:
    rest = [f"{m} k={k}" for m, k, _ in cells if (m, k) not in better]
    return "" if not rest else f"; not in {', '.join(rest)}"


def _g(value) -> str:
    return "n/a" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:.3g}"
