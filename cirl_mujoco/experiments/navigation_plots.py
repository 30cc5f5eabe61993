"""PNG figures of the navigation experiments, drawn with matplotlib's Agg canvas.

Figures are built as `matplotlib.figure.Figure` objects rather than through pyplot, so no global
backend is switched and nothing needs a display.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

MEASURES = (("regret", "regret"), ("kl", "KL(P_GT ‖ P_θ̂)"), ("theta_sq", "‖θ_GT − θ̂‖²"),
            ("reward_l2", "reward map ℓ2, ‖r̂ − r_GT‖₂"))
HUMAN_COLOURS = {"expert": "#7f7f7f", "instructive": "#1f77b4"}


def measure_bars(conditions: list[dict], path: Path) -> None:
    """Experiment 1: one panel per measure, bars (mean ± SEM) per feature count and human model."""
    counts = sorted({c["num_features"] for c in conditions})
    humans = [h for h in HUMAN_COLOURS if any(c["human"] == h for c in conditions)]
    fig = Figure(figsize=(4 * len(MEASURES), 3.4), layout="constrained")
    width = 0.8 / len(humans)
    for ax, (key, label) in zip(fig.subplots(1, len(MEASURES)), MEASURES, strict=True):
        for j, human in enumerate(humans):
            rows = [
                next(c for c in conditions if c["human"] == human and c["num_features"] == k) for k in counts
            ]
            ax.bar(
                np.arange(len(counts)) + (j - (len(humans) - 1) / 2) * width,
                [r[key]["mean"] for r in rows],
                width,
                yerr=[r[key]["sem"] or 0.0 for r in rows],
                capsize=3,
                color=HUMAN_COLOURS[human],
                label=human,
            )
        ax.set_xticks(np.arange(len(counts)), [f"{k} features\n{_n(conditions, k)}" for k in counts])
        ax.set_title(f"{label}, mean ± SEM")
    fig.axes[0].legend(frameon=False)
    fig.savefig(path, dpi=120)


def _n(rows: list[dict], k: int) -> str:
    """'n = N' for feature count k: the samples behind each mean (one figure if all rows agree)."""
    ns = sorted({r["n"] for r in rows if r["num_features"] == k})
    return f"n = {ns[0]}" if len(ns) == 1 else f"n = {ns[0]}–{ns[-1]}"


def lambda_curve(points: list[dict], path: Path) -> None:
    """Experiment 2: instructive regret (mean, ± SEM band) against R's assumed rationality λ, log scale."""
    fig = Figure(figsize=(5, 3.6), layout="constrained")
    ax = fig.subplots()
    for k in sorted({p["num_features"] for p in points}):
        rows = sorted((p for p in points if p["num_features"] == k), key=lambda p: p["lambda"])
        lam = np.array([p["lambda"] for p in rows])
        mean = np.array([p["regret_mean"] for p in rows])
        sem = np.array([p["regret_sem"] or 0.0 for p in rows])
        ax.plot(lam, mean, marker="o", label=f"{k} features, {_n(rows, k)} per λ")
        ax.fill_between(lam, mean - sem, mean + sem, alpha=0.25)
    ax.set_xscale("log")
    ax.set_xlabel("λ (rationality R assumes)")
    ax.set_ylabel("regret of the instructive human")
    ax.set_title("mean; band: ± SEM", fontsize=10)
    ax.legend(frameon=False)
    fig.savefig(path, dpi=120)


def reward_panels(panels: list[dict], centres: np.ndarray, positions: np.ndarray, path: Path) -> None:
    """Experiment 0: reward maps side by side, each with an optional path and the RBF centres.

    Each panel is {"title", "reward" [H, W], "path" (cell indices) or None}.
    """
    fig = Figure(figsize=(4.2 * len(panels), 4.0), layout="constrained")
    for ax, panel in zip(fig.subplots(1, len(panels)), panels, strict=True):
        reward = panel["reward"]
        bound = max(np.abs(reward).max(), 1e-12)
        image = ax.imshow(reward, origin="lower", cmap="RdBu", vmin=-bound, vmax=bound)
        ax.scatter(centres[:, 0], centres[:, 1], marker="x", color="black", label="RBF centres")
        if panel["path"] is not None:
            xy = positions[np.asarray(panel["path"])]
            ax.plot(xy[:, 0], xy[:, 1], color="gold", linewidth=2.5, marker="o", markersize=4)
            ax.scatter(xy[:1, 0], xy[:1, 1], s=80, color="gold", edgecolor="black", zorder=3)
        ax.set_title(panel["title"], fontsize=10)
        ax.set_xticks([])
        ax.set_yticks([])
        fig.colorbar(image, ax=ax, shrink=0.8, label="reward φ(s)ᵀθ")
    fig.savefig(path, dpi=120)
