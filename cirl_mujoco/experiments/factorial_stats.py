"""The paper's analysis of Experiment 1: a factorial ANOVA per measure and Tukey HSD post hoc.

H-policy is within subjects (each θ_GT is demonstrated by both human models) and the number of
features is between subjects (a θ_GT has one dimension), so the factorial repeated-measures design
is a mixed ANOVA (pingouin.mixed_anova); with a single feature count it is a one-way repeated-
measures ANOVA (pingouin.rm_anova). Tukey HSD over the conditions is statsmodels'. Statistics that
come out undefined (a measure with no variance) are reported as null, never as NaN.
"""

from __future__ import annotations

import math
import warnings
from itertools import combinations

import numpy as np
import pandas as pd
import pingouin
from statsmodels.stats.multicomp import pairwise_tukeyhsd


def _number(value) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def mean_sem(values) -> dict:
    """Mean and standard error of the mean (ddof = 1)."""
    values = np.asarray(values, dtype=np.float64)
    return {"mean": _number(values.mean()), "sem": _number(values.std(ddof=1) / math.sqrt(len(values)))}


def _effect(table: pd.DataFrame, source: str) -> tuple[float | None, float | None]:
    """(F, p) of one ANOVA row; both null where pingouin leaves F out or reports it NaN or inf."""
    if "F" not in table.columns:
        return None, None
    f = _number(table.loc[source, "F"])
    p_column = "p_unc" if "p_unc" in table.columns else "p-unc"  # newer pingouin spells it p_unc
    return (None, None) if f is None else (f, _number(table.loc[source, p_column]))


def anova(frame: pd.DataFrame, measure: str) -> dict:
    """F and p of the human factor, the feature-count factor and their interaction for `measure`.

    `frame` has one row per (subject, human) with columns subject, human, num_features, measure.
    Where both human models give every subject the same value (η = 0 makes instructive the expert)
    the within-subject error is zero and the human and interaction F are undefined: null, not the
    ±1e-15 rounding noise pingouin would report.
    """
    with warnings.catch_warnings():  # zero-variance data: pingouin divides by zero, _effect says null
        warnings.simplefilter("ignore", RuntimeWarning)
        if frame["num_features"].nunique() > 1:
            table = pingouin.mixed_anova(
                data=frame, dv=measure, within="human", between="num_features", subject="subject"
            )
            sources = {"human": "human", "interaction": "Interaction", "features": "num_features"}
        else:
            table = pingouin.rm_anova(data=frame, dv=measure, within="human", subject="subject")
            sources = {"human": "human"}
    table = table.set_index("Source")
    paired = frame.pivot(index="subject", columns="human", values=measure)
    if paired.nunique(axis=1).eq(1).all():  # the human models agree on every subject: no within error
        sources.pop("human"), sources.pop("interaction", None)
    result = {}
    for name in ("human", "interaction", "features"):
        f, p = _effect(table, sources[name]) if name in sources else (None, None)
        result[f"{name}_F"], result[f"{name}_p"] = f, p
    return result


def tukey(frame: pd.DataFrame, measure: str) -> list[dict]:
    """Tukey HSD between every pair of conditions "human, k=K" (family-wise α = 0.05)."""
    groups = frame["human"] + ", k=" + frame["num_features"].astype(str)
    result = pairwise_tukeyhsd(frame[measure].to_numpy(), groups.to_numpy(), alpha=0.05)
    pairs = combinations(result.groupsunique, 2)
    return [
        {
            "group1": str(a),
            "group2": str(b),
            "meandiff": _number(diff),
            "p_adj": _number(p),
            "lower": _number(low),
            "upper": _number(high),
            "reject": bool(reject),
        }
        for (a, b), diff, p, (low, high), reject in zip(
            pairs, result.meandiffs, result.pvalues, result.confint, result.reject, strict=True
        )
    ]
