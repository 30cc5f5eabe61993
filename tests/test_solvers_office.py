"""The office-supply game solved as a general CIRL game, against the reduction and the ACIRL pairs."""

import numpy as np
import pytest

from cirl_mujoco.core import solve
from cirl_mujoco.domains.office.game import office_supply_game
from cirl_mujoco.experiments.office_general import compare, format_table


@pytest.mark.parametrize("resolution", [3, 5])
def test_naive_and_generalized_agree_on_office_game(resolution):
    game = office_supply_game(resolution)
    assert solve(game, "generalized").value == pytest.approx(solve(game, "naive").value, abs=1e-9)


def test_optimal_pair_bounds_the_acirl_pairs():
    result = compare(101)
    assert result["optimal_value"] >= result["br_br_pair_value"] - 1e-9
    assert result["br_br_pair_value"] > result["expert_pair_value"] + 0.1
    # one round of best responses already reaches the optimum of this two-round game
    assert result["br_br_pair_value"] == pytest.approx(result["optimal_value"], abs=1e-9)
    rule = result["optimal_human_rule"]
    assert [r["action"] for r in rule] == [[0, 2], [1, 1], [2, 0]]
    assert rule[0]["theta_to"] < 0.5 < rule[1]["theta_to"]  # not π_E's switch at 0.5: H teaches
    assert result["optimal_robot_replies"] == {"0,2": [0, 90], "1,1": [50, 50], "2,0": [90, 0]}
    assert "optimal pair" in format_table(result)


def test_generalized_value_is_the_expected_return_under_the_prior():
    game = office_supply_game(11)
    result = solve(game, "generalized")
    alphas = result.policy.alpha_set(0, 0)
    assert result.value == pytest.approx(np.max(alphas.vectors @ game.prior))
