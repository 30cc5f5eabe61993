"""fit-human (play/fit.py): Boltzmann β recovered from play of known β, a behaviour-cloned policy
that learns what no softmax does, leave-one-participant-out validation, and `fitted:OUT` as a
human model in evaluate, the leaderboard and the population."""

import json

import numpy as np
import pytest
from cli_errors import one_line_error

from cirl_mujoco import cli
from cirl_mujoco.agents import population
from cirl_mujoco.agents.finite import softmax_policy
from cirl_mujoco.agents.imperfect import SoftmaxExpertHuman
from cirl_mujoco.agents.protocol import Observation
from cirl_mujoco.agents.registry import make_human
from cirl_mujoco.domains import registry
from cirl_mujoco.experiments.episodes import agents_record
from cirl_mujoco.play.decisions import decisions, scaled_values
from cirl_mujoco.play.models import boltzmann_probs, fit_beta
from cirl_mujoco.play.record import read_play, write_play
from cirl_mujoco.play.synthetic import softmax_play

TASK = "chef-world-shared"
BETAS = {"beta-1": 1.0, "beta-4": 4.0, "beta-15": 15.0}
# What 400 episodes a participant give back: over 10 disjoint datasets of each β the largest
# relative error was 17% (scripts/fit_human_recovery.py, README); 200 episodes gave up to 30%.
EPISODES, RELATIVE_ERROR = 400, 0.20


@pytest.fixture(scope="module")
def known(tmp_path_factory):
    """Play of three softmax participants of known β, one file each, and its boltzmann fit."""
    folder = tmp_path_factory.mktemp("known")
    records = softmax_play(TASK, BETAS, EPISODES)
    files = []
    for name in BETAS:
        files.append(folder / f"{name}.jsonl")
        write_play(files[-1], [r for _, r in records if r["participant"] == name])
    out = folder / "fit.json"
    assert cli.main(["fit-human", "--data", *map(str, files), "--model", "boltzmann", "--json", str(out)]) == 0
    return files, json.loads(out.read_text()), out


def test_the_fitted_values_are_the_softmax_humans():
    """P(a) ∝ exp(β · scaled values) is exactly the softmax human's policy, at every decision."""
    game = registry.load(TASK).game
    policy = softmax_policy(game, 4.0)
    for t in range(game.horizon):
        for s in range(game.num_states):
            for k in range(game.num_theta):
                values = scaled_values(game, t, s, k)
                assert np.allclose(boltzmann_probs(values[None], 4.0)[0], policy[t][s, k], atol=1e-12)


def test_each_participants_beta_comes_back(known, capsys):
    _, fit, _ = known
    capsys.readouterr()
    assert set(fit["participants"]) == set(BETAS)
    for name, beta in BETAS.items():
        entry = fit["participants"][name]
        assert entry["episodes"] == EPISODES and entry["at_bound"] is None
        assert abs(entry["beta"] - beta) <= RELATIVE_ERROR * beta, (name, entry)
        assert abs(entry["beta"] - beta) <= 3 * entry["beta_se"], (name, entry)
    pooled = fit["pooled"]
    assert pooled["episodes"] == 3 * EPISODES
    assert pooled["decisions"] == sum(e["decisions"] for e in fit["participants"].values())
    assert min(BETAS.values()) < pooled["beta"] < max(BETAS.values())


def test_validation_holds_each_participant_out(known):
    _, fit, _ = known
    validation = fit["validation"]
    assert validation["protocol"] == "leave-one-participant-out"
    assert [r["held_out"] for r in validation["rows"]] == list(BETAS)
    for row in validation["rows"]:
        models = row["models"]
        assert set(models) == {"boltzmann", "uniform", "expert", "rational"}
        assert models["uniform"]["nll"] == pytest.approx(np.log(5))
        assert models["uniform"]["accuracy"] == pytest.approx(0.2)
        # β fitted on the other two participants, not on this one
        others = [fit["participants"][p] for p in BETAS if p != row["held_out"]]
        assert min(o["beta"] for o in others) <= models["boltzmann"]["beta"] <= max(o["beta"] for o in others)
        assert models["boltzmann"]["nll"] > fit["participants"][row["held_out"]]["nll"]  # held out costs
    mean = validation["mean"]
    assert mean["boltzmann"]["nll"] < mean["expert"]["nll"] < mean["uniform"]["nll"]


def test_a_fitted_boltzmann_model_plays_the_pooled_beta(known, capsys, tmp_path):
    _, fit, out = known
    human = make_human(f"fitted:{out}", family="finite")
    assert isinstance(human, SoftmaxExpertHuman) and human.beta == fit["pooled"]["beta"]
    assert cli.main(["evaluate", TASK, "--robot", "bayes", "--human", f"fitted:{out}", "--episodes", "5",
                     "--abstract", "--out", str(tmp_path / "ev")]) == 0
    assert "fitted:" in capsys.readouterr().out


def test_fitted_models_join_the_population_and_their_rows_follow_the_file(known, tmp_path):
    _, _, out = known
    name = f"population+fitted:{out}"
    members = population.members("finite", name)
    assert len(members) == len(population.members("finite")) + 1 and members[-1].human == f"fitted:{out}"
    drawn = {population.draw("finite", seed, name).name for seed in range(200)}
    assert f"fitted:{out}" in drawn
    before = agents_record("irl", name, "finite", None, None)
    copy = tmp_path / "fit.json"
    copy.write_bytes(out.read_bytes())
    fit = json.loads(copy.read_text())
    fit["pooled"]["beta"] = 2.0
    copy.write_text(json.dumps(fit))
    changed = agents_record("irl", f"population+fitted:{copy}", "finite", None, None)
    assert json.loads(before)["human"]["fitted"][f"fitted:{out}"] != json.loads(changed)["human"]["fitted"][
        f"fitted:{copy}"]


def test_leaderboard_scores_fitted_humans_where_they_play(known, tmp_path, capsys):
    _, _, out = known
    assert cli.main(["leaderboard", "--abstract", "--tasks", TASK, "goal-reaching-k10", "--robots", "irl",
                     "--humans", f"fitted:{out}", f"population+fitted:{out}", "--episodes", "3",
                     "--out", str(tmp_path / "lb")]) == 0
    capsys.readouterr()
    board = json.loads((tmp_path / "lb" / "leaderboard.json").read_text())
    assert {(e["task"], e["human"]) for e in board["entries"]} == {
        ("chef-world-shared-v1", f"fitted:{out}"), ("chef-world-shared-v1", f"population+fitted:{out}")}
    assert all(s["other_family"] for s in board["not_applicable"] if s["task"] == "goal-reaching-k10-v1")


@pytest.fixture(scope="module")
def myopic(tmp_path_factory):
    """Two participants playing the myopic human (no softmax of the values plays like it)."""
    folder = tmp_path_factory.mktemp("myopic")
    files = []
    for i in range(2):
        files.append(folder / f"m{i}.jsonl")
        assert cli.main(["evaluate", TASK, "--robot", "irl", "--human", "myopic", "--episodes", "30", "--seed",
                         str(30 * i), "--abstract", "--out", str(folder / f"ev{i}"), "--record-play", str(files[-1]),
                         "--participant", f"m{i}"]) == 0
    out = folder / "bc.json"
    assert cli.main(["fit-human", "--data", *map(str, files), "--model", "bc", "--json", str(out)]) == 0
    return files, json.loads(out.read_text()), out


def test_behaviour_cloning_learns_what_no_softmax_does(myopic, capsys):
    _, fit, _ = myopic
    capsys.readouterr()
    mean = fit["validation"]["mean"]
    assert set(mean) == {"bc", "boltzmann", "uniform", "expert", "rational"}
    assert mean["bc"]["accuracy"] > 0.95 and mean["bc"]["accuracy"] > mean["boltzmann"]["accuracy"] + 0.3
    assert mean["bc"]["nll"] < min(mean[m]["nll"] for m in ("boltzmann", "uniform", "expert", "rational"))
    network = fit["pooled"]["network"]
    assert network["task"] == "chef-world-shared-v1" and network["shape"]["actions"] == 5


def test_a_cloned_human_plays_as_the_person_did(myopic, tmp_path):
    files, fit, out = myopic
    again = tmp_path / "again.json"
    assert cli.main(["fit-human", "--data", *map(str, files), "--model", "bc", "--json", str(again)]) == 0
    assert json.loads(again.read_text())["pooled"]["network"] == fit["pooled"]["network"]  # same seed, same bits
    play = tmp_path / "cloned.jsonl"  # new episodes, played by the clone
    assert cli.main(["evaluate", TASK, "--robot", "irl", "--human", f"fitted:{out}", "--episodes", "20", "--seed",
                     "100", "--abstract", "--out", str(tmp_path / "ev"), "--record-play", str(play)]) == 0
    game, myopic_human = registry.load(TASK).game, make_human("myopic", family="finite")
    agree = total = 0
    for _, record in read_play(play):
        myopic_human.reset(registry.load(TASK).human_info(0, record["theta_index"]))
        for step in record["steps"]:
            seen = step["observation"]
            if not scaled_values(game, step["t"], seen["state"], record["theta_index"]).any():
                continue
            observation = Observation(step["t"], seen["state"], seen["human_action"], seen["robot_action"])
            agree += myopic_human.act(observation) == step["human_action"]
            total += 1
    assert total > 50 and agree / total > 0.95, (agree, total)


def test_bad_input_is_one_line(known, myopic, tmp_path, capsys):
    files, _, out = known
    good = files[0].read_text().splitlines()
    broken = tmp_path / "broken.jsonl"
    broken.write_text("\n".join([good[0], good[1][:-5], good[2]]) + "\n")
    result = tmp_path / "fit.json"
    base = ["fit-human", "--json", str(result), "--data"]
    one_line_error(capsys, [*base, str(files[0]), str(broken)], f"{broken}:2: not JSON")
    one_line_error(capsys, [*base, str(files[0]), "--model", "nope"], "--model must be one of boltzmann, bc")
    one_line_error(capsys, [*base, str(files[0]), "--model", "bc", "--device", "toaster"], "--device must")
    record = json.loads(good[0])
    changed = tmp_path / "changed.jsonl"
    changed.write_text(json.dumps({**record, "spec_hash": "0" * 64}) + "\n")
    one_line_error(capsys, [*base, str(changed)], f"{changed}:1: chef-world-shared-v1's spec has changed")
    other = tmp_path / "other.jsonl"
    assert cli.main(["evaluate", "chef-world-trio", "--robot", "irl", "--human", "expert", "--episodes", "2",
                     "--abstract", "--out", str(tmp_path / "ev"), "--record-play", str(other)]) == 0
    one_line_error(capsys, [*base, str(files[0]), str(other), "--model", "bc"], "fit each apart")
    reach = tmp_path / "reach.jsonl"
    assert cli.main(["evaluate", "goal-reaching", "--robot", "irl", "--human", "expert", "--episodes", "1",
                     "--abstract", "--out", str(tmp_path / "gr"), "--record-play", str(reach)]) == 0
    one_line_error(capsys, [*base, str(reach)], f"{reach}:1: goal-reaching-v1 is goal reaching play")
    empty = tmp_path / "empty.jsonl"
    empty.write_text("")
    one_line_error(capsys, [*base, str(empty)], "no episodes in")
    assert not result.exists()
    evaluate = ["evaluate", TASK, "--robot", "irl", "--abstract", "--episodes", "1", "--out", str(tmp_path / "e2")]
    one_line_error(capsys, [*evaluate, "--human", f"fitted:{tmp_path / 'missing.json'}"], "cannot read the fitted")
    one_line_error(capsys, [*evaluate, "--human", f"fitted:{files[0]}"], "is not a fit-human result")
    one_line_error(capsys, [*evaluate, "--human", "population+softmax"], "only fitted human models")
    one_line_error(capsys, [*evaluate, "--human", f"fitted:{out}", "--beta", "2"], "takes no option --beta")
    _, _, bc_out = myopic
    one_line_error(capsys, ["evaluate", "chef-world-trio", "--robot", "irl", "--abstract", "--episodes", "1",
                             "--out", str(tmp_path / "e3"), "--human", f"fitted:{bc_out}"],
                    "was cloned from play of chef-world-shared-v1")


def test_one_participant_is_fitted_but_not_validated(known):
    files, _, _ = known
    from cirl_mujoco.play.fit import fit

    result = fit([files[1]], "boltzmann")
    assert list(result["participants"]) == ["beta-4"] and result["validation"]["rows"] == []
    assert "needs two or more" in result["validation"]["note"]


def test_fit_beta_at_the_bounds():
    values = np.array([[0.0, -1.0], [0.0, -0.5]])
    assert fit_beta(values, np.array([0, 0]))["at_bound"] == "upper"  # never left the best action
    assert fit_beta(values, np.array([1, 1]))["at_bound"] == "lower"  # always chose against the values
    d = decisions(softmax_play(TASK, {"p": 4.0}, 5), references=())
    assert len(d) > 0 and d.values.max() == 0.0 and d.values.min() == -1.0
