"""The experiment figures say what they show: n per mean, what the error bars and bands are, what the
colour bars measure."""

import numpy as np
import pytest
from matplotlib.figure import Figure

from cirl_mujoco.experiments import navigation_plots


@pytest.fixture
def saved(monkeypatch):
    """The figures the plot functions save, instead of their files."""
    figures = []
    monkeypatch.setattr(Figure, "savefig", lambda self, *args, **kwargs: figures.append(self))
    return figures


def _texts(fig):
    ax_texts = [ax.get_title() for ax in fig.axes] + [ax.get_ylabel() for ax in fig.axes]
    ticks = [t.get_text() for ax in fig.axes for t in ax.get_xticklabels()]
    legends = [t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()]
    return ax_texts, ticks, legends


def test_measure_bars_state_n_and_sem(saved, tmp_path):
    stats = {"mean": 1.0, "sem": 0.1}
    conditions = [{"human": h, "num_features": k, "n": 7, "regret": stats, "kl": stats, "theta_sq": stats,
                   "reward_l2": stats}
                  for k in (3, 10) for h in ("expert", "instructive")]
    navigation_plots.measure_bars(conditions, tmp_path / "bars.png")
    titles, ticks, _ = _texts(saved[0])
    assert all(t.endswith("mean ± SEM") for t in titles[:3])
    assert ticks[:2] == ["3 features\nn = 7", "10 features\nn = 7"]


def test_lambda_curve_states_n_and_the_band(saved, tmp_path):
    points = [{"lambda": lam, "num_features": 3, "n": 5, "regret_mean": 0.2, "regret_sem": 0.01} for lam in (0.1, 1)]
    navigation_plots.lambda_curve(points, tmp_path / "curve.png")
    titles, _, legends = _texts(saved[0])
    assert titles[0] == "mean; band: ± SEM" and legends == ["3 features, n = 5 per λ"]


def test_reward_panels_label_their_colour_bars(saved, tmp_path):
    panel = {"title": "t", "reward": np.zeros((3, 3)), "path": None}
    navigation_plots.reward_panels([panel, panel], np.array([[1.0, 1.0]]), np.zeros((9, 2)), tmp_path / "f.png")
    colour_bars = [ax for ax in saved[0].axes if ax.get_ylabel()]
    assert [ax.get_ylabel() for ax in colour_bars] == ["reward φ(s)ᵀθ"] * 2
