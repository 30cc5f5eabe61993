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
    ±1e-15 rounding noise pingouin would report. The interaction tests whether the gap between the
    human models differs across feature counts in the measure's own units (absolute).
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


def human_effect_by_count(frame: pd.DataFrame, measure: str) -> dict[str, dict]:
    """Per feature count k: F and p of the human factor alone (a one-way repeated-measures ANOVA
    over that k's subjects), keyed by str(k)."""
    return {
        str(k): {key: anova(part, measure)[key] for key in ("human_F", "human_p")}
        for k, part in frame.groupby("num_features", sort=True)
    }


def gaps(frame: pd.DataFrame, measure: str) -> dict[str, dict]:
    """Per feature count k: both human models' means, the expert's minus the instructive's
    (absolute) and that over the expert's mean (relative: the share of the expert's error that
    teaching removes), keyed by str(k)."""
    means = frame.groupby(["num_features", "human"])[measure].mean().unstack("human")
    result = {}
    for k, row in means.iterrows():
        gap = row["expert"] - row["instructive"]
        result[str(k)] = {"expert": _number(row["expert"]), "instructive": _number(row["instructive"]),
                          "absolute": _number(gap),
                          "relative": _number(gap / row["expert"]) if row["expert"] else None}
    return result


def relative_interaction(frame: pd.DataFrame, measure: str) -> dict:
    """F and p of the human × feature-count interaction with each k's values divided by that k's
    expert mean: whether the relative gap, not the absolute one, differs across feature counts."""
    scale = frame[frame["human"] == "expert"].groupby("num_features")[measure].mean()
    scaled = frame.assign(**{measure: frame[measure] / frame["num_features"].map(scale)})
    result = anova(scaled, measure)
    return {"interaction_F": result["interaction_F"], "interaction_p": result["interaction_p"]}


def trend(gaps_by_count: dict[str, dict], key: str) -> float | None:
    """The least-squares slope of the gap `key` ("absolute" or "relative") against k: its sign says
    whether the gap grows (+) or shrinks (−) with the number of features."""
    points = [(int(k), g[key]) for k, g in gaps_by_count.items() if g[key] is not None]
    if len(points) < 2:
        return None
    ks, values = np.array(points, dtype=np.float64).T
    return _number(np.polyfit(ks, values, 1)[0])
