"""The fidelity experiment: its figures, their intervals, resuming, and Ray agreeing with local runs."""

import json

import pytest
from statsmodels.stats.proportion import proportion_confint

from cirl_mujoco import cli
from cirl_mujoco.experiments.fidelity import summarize, wilson


@pytest.mark.parametrize("k, n", [(0, 10), (3, 10), (10, 10), (97, 100), (1, 1)])
def test_wilson_matches_statsmodels(k, n):
    low, high = proportion_confint(k, n, alpha=0.05, method="wilson")
    figure = wilson(k, n)
    assert figure["rate"] == pytest.approx(k / n) and figure["n"] == n
    assert figure["low"] == pytest.approx(low, abs=1e-12) and figure["high"] == pytest.approx(high, abs=1e-12)


def _row(seed, effect, intended, status="ok", agree=True, picks=(True,), classes=None):
    classes = classes or ["box"] * len(picks)
    return {
        "seed": seed, "theta": 0.5, "return_physical": 1.0 if agree else 0.0, "return_abstract": 1.0,
        "agree": agree, "stopped_early": None, "max_deviation_m": 0.003,
        "primitives": [{"actor": "robot", "kind": "pick", "success": s, "item": f"item_{i}", "class": c}
                       for i, (s, c) in enumerate(zip(picks, classes, strict=True))],
        "actions": [{"actor": "robot", "status": status, "effect": effect, "intended": intended}],
    }


def test_summary_counts_an_ok_whose_read_back_disagrees():
    rows = [_row(0, {"pot": 1}, {"pot": 1}), _row(1, {}, {"pot": 1}), _row(2, {}, {"pot": 1}, status="missed",
                                                                         agree=False, picks=(False,))]
    figures = summarize(rows)
    assert figures["ok_but_wrong"]["n"] == 2 and figures["ok_but_wrong"]["rate"] == 0.5
    assert figures["pick_success"]["n"] == 3 and figures["pick_success"]["rate"] == pytest.approx(2 / 3)
    assert figures["outcome_agreement"]["rate"] == pytest.approx(2 / 3)
    assert figures["return_gap"]["mean"] == pytest.approx(-1 / 3) and figures["statuses"] == {"missed": 1, "ok": 2}
    assert figures["human_success"]["n"] == 0


def test_pick_success_is_reported_by_object_class():
    rows = [_row(0, {}, {}, picks=(True, False, True), classes=["sphere", "sphere", "box"]),
            _row(1, {}, {}, picks=(True, True), classes=["cylinder", "sphere"])]
    rows[1]["primitives"].append({"actor": "human", "kind": "pick", "success": False, "item": "t", "class": "box"})
    by_class = summarize(rows)["pick_success_by_class"]
    assert by_class == {"box": wilson(1, 1), "cylinder": wilson(1, 1), "sphere": wilson(2, 3)}


def test_pick_success_is_reported_by_approach_and_by_class_and_approach():
    rows = [_row(0, {}, {}, picks=(True, False, True), classes=["tall box", "tall box", "box"])]
    rows[0]["primitives"][0]["approach"] = rows[0]["primitives"][1]["approach"] = "side"
    rows[0]["primitives"][2]["approach"] = "top"
    rows.append(_row(1, {}, {}, picks=(True,), classes=["tall box"]))  # a row written before approaches: top
    figures = summarize(rows)
    assert figures["pick_success_by_approach"] == {"side": wilson(1, 2), "top": wilson(2, 2)}
    assert figures["pick_success_by_class_and_approach"] == {
        "box/top": wilson(1, 1), "tall box/side": wilson(1, 2), "tall box/top": wilson(1, 1)}
    assert figures["pick_success_by_class"]["tall box"] == wilson(2, 3)


def test_human_success_counts_the_hands_actions_that_meant_to_move_something():
    human = [
        {"actor": "human", "status": "ok", "effect": {"pot": 1}, "intended": {"pot": 1}},
        {"actor": "human", "status": "dropped", "effect": {}, "intended": {"pot": 1}},
        {"actor": "human", "status": "missed", "effect": {}, "intended": {"pot": 1}},
        {"actor": "human", "status": "ok", "effect": {}, "intended": {}},  # a wait
    ]
    rows = [{**_row(0, {"pot": 1}, {"pot": 1}), "actions": human}]
    figure = summarize(rows)["human_success"]
    assert figure["n"] == 3 and figure["rate"] == pytest.approx(1 / 3)
    assert figure == wilson(1, 3)


def _fidelity(tmp_path, name, episodes, *extra):
    out = tmp_path / name
    argv = ["experiment", "fidelity", "--task", "chef-world-small", "--episodes", str(episodes), "--out", str(out)]
    assert cli.main(argv + list(extra)) == 0
    return out, json.loads((out / "fidelity.json").read_text())


def test_fidelity_runs_resumes_and_reports_every_figure(tmp_path, capsys):
    out, first = _fidelity(tmp_path, "f", 2, "--level", "hard")
    for key in ("pick_success", "human_success", "outcome_agreement", "ok_but_wrong"):
        assert set(first[key]) == {"rate", "low", "high", "n"}
    assert first["ok_but_wrong"]["rate"] == 0.0 and first["episodes"] == 2 and first["level"] == "hard"
    assert first["pick_success_by_class"] == {"box": first["pick_success"]}  # the kitchen's units are boxes
    assert {"mean", "low", "high", "n"} <= set(first["return_gap"])
    assert (out / "fidelity.png").stat().st_size > 0
    assert first["config"]["overrides"] == {"scene": {"randomization": {"level": "hard"}}}
    assert first["controller"] == "diff-ik" and 0 < first["median_deviation_m"] <= first["max_deviation_m"]
    assert "controller diff-ik" in capsys.readouterr().out
    _, more = _fidelity(tmp_path, "f", 3, "--level", "hard")
    assert "found 2 of 3 episodes done" in capsys.readouterr().err
    assert more["episodes"] == 3


def test_fidelity_names_the_arm_controller_it_ran(tmp_path, capsys):
    _, result = _fidelity(tmp_path, "osc", 1, "--set", "scene.controller=osc")
    assert result["controller"] == "osc" and result["pick_success"]["n"] > 0
    assert "controller osc" in capsys.readouterr().out


def test_ray_gives_the_rows_local_processes_give(tmp_path):
    local, _ = _fidelity(tmp_path, "local", 2, "--workers", "2")
    ray, _ = _fidelity(tmp_path, "ray", 2, "--executor", "ray", "--workers", "2")

    def rows(out):
        return sorted((json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()),
                      key=lambda r: r["seed"])

    assert rows(local) == rows(ray)


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--task", "goal-reaching"], "fidelity needs a finite-game task"),
        (["--episodes", "0"], "--episodes must be in [1, 100,000]"),
        (["--level", "chaos"], "level must be one of none, nominal, hard"),
        (["--samples", "5"], "--samples applies to the navigation experiments only"),
        (["--executor", "cloud"], "--executor must be one of local, ray"),
        (["--address", "10.0.0.1:6379"], "--address names a Ray cluster; it needs --executor ray"),
        (["--robot", "nope"], "unknown robot 'nope'"),
        (["--set", "scene.human.fumble_rate=1.5"], "'scene.human.fumble_rate' must lie in [0, 1], got 1.5"),
    ],
)
def test_bad_fidelity_input_is_one_line(tmp_path, capsys, extra, message):
    out = tmp_path / "f"
    assert cli.main(["experiment", "fidelity", "--out", str(out), *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
    assert not out.exists()
