"""The navigation experiments end to end through the CLI, bad input, and resuming after a kill."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest
from volatile import comparable

from cirl_mujoco.cli import main
from cirl_mujoco.errors import UserError
from cirl_mujoco.experiments import factorial_stats
from cirl_mujoco.experiments.navigation_units import load_executor_factory
from cirl_mujoco.experiments.results_store import ResultsStore

SMALL = ["--set", "instructive.validation_samples=3", "--set", "instructive.eta_grid=[0.0, 1.0, 10.0]"]


def _run(capsys, *args):
    code = main(["experiment", *args])
    return code, capsys.readouterr()


def test_instructive_vs_expert_end_to_end(tmp_path, capsys):
    out, target = tmp_path / "run", tmp_path / "result.json"
    code, _ = _run(
        capsys,
        "instructive-vs-expert",
        "--samples",
        "4",
        "--features",
        "2",
        "3",
        "--out",
        str(out),
        "--json",
        str(target),
        "--seed",
        "5",
        *SMALL,
    )
    assert code == 0
    result = json.loads(target.read_text())
    assert result == json.loads((out / "instructive-vs-expert.json").read_text())
    assert [(c["human"], c["num_features"], c["n"]) for c in result["conditions"]] == [
        ("expert", 2, 4),
        ("instructive", 2, 4),
        ("expert", 3, 4),
        ("instructive", 3, 4),
    ]
    measures = ("regret", "kl", "theta_sq", "reward_l2")
    for c in result["conditions"]:
        assert set(c) == {"human", "num_features", "n", *measures}
        assert c["regret"]["mean"] >= 0 and c["kl"]["sem"] >= 0
    rows = [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()]
    for c in result["conditions"]:  # ‖θ_GT − θ̂‖², the paper's measure, from the rows' θ and θ̂
        mine = [r for r in rows if r["stream"] == "test" and r["human"] == c["human"]
                and r["num_features"] == c["num_features"]]
        sq = [sum((a - b) ** 2 for a, b in zip(r["theta"], r["theta_hat"], strict=True)) for r in mine]
        assert c["theta_sq"]["mean"] == pytest.approx(np.mean(sq), rel=1e-12)
    for measure in measures:
        a = result["anova"][measure]
        assert set(a["pooled"]) >= {"human_F", "human_p", "interaction_F", "interaction_p"}
        assert set(a["by_count"]) == {"2", "3"} and set(a["interaction"]) == {"absolute", "relative"}
        assert len(result["tukey"][measure]) == 6  # every pair of the four conditions
        for k, effect in a["by_count"].items():
            means = {c["human"]: c[measure]["mean"] for c in result["conditions"] if c["num_features"] == int(k)}
            gap = effect["gap"]
            assert gap["absolute"] == pytest.approx(means["expert"] - means["instructive"], rel=1e-12, abs=1e-15)
            assert gap["relative"] == pytest.approx(gap["absolute"] / means["expert"], rel=1e-12)
    assert result["claims"][0]["claim"].startswith("for all measures") and len(result["claims"]) == 1 + 4 + 2
    assert all(c["verdict"] in ("holds", "holds in part", "does not") for c in result["claims"])
    assert 0 <= result["regret_diagnostics"]["ties"]["tied_subjects"] <= 1
    assert set(result["eta"]) == {"2", "3"} and all(e in (0.0, 1.0, 10.0) for e in result["eta"].values())
    assert result["eta_selection"]["2"]["source"] == "cross-validation"
    assert result["search_gap"]["2"]["n"] == 3 and result["search_gap"]["2"]["mean_gap"] >= -1e-12
    assert (
        result["config"]["seed"] == 5
        and result["config"]["task_config"]["instructive"]["validation_samples"] == 3
    )
    run = json.loads((out / "run.json").read_text())
    assert run["seed"] == 5 and run["config"] == result["config"] and "torch" in run["versions"]
    assert (out / "instructive-vs-expert.png").stat().st_size > 1000
    rows = [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()]
    test_rows = [r for r in rows if r["stream"] == "test"]
    assert len(test_rows) == 16
    assert all(len(r["centres"]) == r["num_features"] == len(r["theta"]) for r in test_rows)
    # within subjects: both human models saw the same θ_GT and centres for each test index
    by_subject = {}
    for r in test_rows:
        by_subject.setdefault((r["num_features"], r["index"]), set()).add(
            json.dumps([r["theta"], r["centres"]])
        )
    assert all(len(v) == 1 for v in by_subject.values())


def test_lambda_sweep_and_figure0(tmp_path, capsys):
    code, _ = _run(
        capsys,
        "lambda-sweep",
        "--samples",
        "3",
        "--lambdas",
        "0.1",
        "1",
        "--out",
        str(tmp_path / "l"),
        *SMALL,
    )
    assert code == 0
    sweep = json.loads((tmp_path / "l" / "lambda-sweep.json").read_text())
    assert [p["lambda"] for p in sweep["points"]] == [0.1, 1.0]
    assert all(p["n"] == 3 and p["regret_mean"] >= 0 for p in sweep["points"])
    assert (tmp_path / "l" / "lambda-sweep.png").exists()
    code, captured = _run(capsys, "figure0", "--eta", "1.0", "--out", str(tmp_path / "f"))
    assert code == 0 and "figure0" in captured.out
    figure = json.loads((tmp_path / "f" / "figure0.json").read_text())
    assert figure["eta"] == 1.0 and len(figure["theta"]) == 3
    assert len(figure["expert"]["demo"]) == len(figure["instructive"]["demo"]) == 9
    assert (tmp_path / "f" / "figure0.png").stat().st_size > 1000


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["instructive-vs-expert", "--features", "0"], "--features must be ≥ 1"),
        (["instructive-vs-expert", "--features", "101"], "num_features"),
        (["instructive-vs-expert", "--set", "sigma=0"], "'sigma' (RBF width σ) must be > 0"),
        (["instructive-vs-expert", "--set", "rationality=-1"], "'rationality' (λ) must be > 0"),
        (["lambda-sweep", "--lambdas", "0.1", "0"], "--lambdas (λ) must all be > 0"),
        (["instructive-vs-expert", "--eta", "-0.5"], "--eta must be ≥ 0"),
        (["instructive-vs-expert", "--set", "instructive.eta_grid=[0.0, -1.0]"], "η must be ≥ 0"),
        (["instructive-vs-expert", "--set", "instructive.eta_grid=[0.0, inf]"],
         "'instructive.eta_grid' must be finite"),
        (["instructive-vs-expert", "--eta", "inf"], "--eta must be ≥ 0 and finite"),
        (["instructive-vs-expert", "--eta", "nan"], "--eta must be ≥ 0 and finite"),
        (["lambda-sweep", "--lambdas", "1", "inf"], "--lambdas (λ) must all be > 0 and finite"),
        (["instructive-vs-expert", "--set", "sigma=inf"], "'sigma' must be finite"),
        (["instructive-vs-expert", "--set", "rationality=nan"], "'rationality' must be finite"),
        (["instructive-vs-expert", "--samples", "1"], "--samples must be in [2, 100,000]"),
        (["instructive-vs-expert", "--samples", "1000000000"], "--samples must be in [2, 100,000]"),
        (["instructive-vs-expert", "--workers", "100000"], "--workers must be in [1, 256]"),
        (["instructive-vs-expert", "--set", "grid.width=100000", "--set", "grid.height=100000"],
         "'grid.width × grid.height' must be at most 10,000, got 10,000,000,000"),
        (["instructive-vs-expert", "--set", "instructive.validation_samples=10000000"],
         "'instructive.validation_samples' must be at most 100,000"),
        (["instructive-vs-expert", "--set", "irl.bound=0"], "'irl.bound' must be in (0, 1000], got 0.0"),
        (["instructive-vs-expert", "--set", "irl.bound=1e300"], "'irl.bound' must be in (0, 1000]"),
        (["bogus"], "unknown experiment 'bogus'"),
        (["figure0", "--samples", "5"], "figure0 draws one game: it takes no --samples"),
        (["instructive-vs-expert", "--set", "nosuchkey=1"], "unknown key 'nosuchkey'"),
        (["lambda-sweep", "--set", "learning_steps=12", "--set", "horizon=20"], "use 'beam'"),
    ],
)
def test_bad_input_is_one_clear_line(capsys, tmp_path, args, message):
    code, captured = _run(capsys, *args, "--out", str(tmp_path / "x"))
    assert code == 2
    assert message in captured.err and captured.err.count("\n") == 1
    assert list(tmp_path.iterdir()) == []  # not even the folder


def test_statistics_of_identical_human_models_are_null_not_nan():
    frame = pd.DataFrame(
        {
            "subject": ["a", "a", "b", "b", "c", "c", "d", "d"],
            "human": ["expert", "instructive"] * 4,
            "num_features": [2] * 4 + [3] * 4,
            "regret": [0.1, 0.1, 0.2, 0.2, 0.4, 0.4, 0.3, 0.3],
        }
    )
    for part in (frame, frame[frame["num_features"] == 2]):
        result = factorial_stats.anova(part, "regret")
        assert result["human_F"] is None and result["human_p"] is None
        json.dumps(factorial_stats.tukey(part, "regret"), allow_nan=False)
    assert factorial_stats.anova(frame, "regret")["features_F"] is not None


def test_a_missing_physics_executor_is_a_clear_error():
    with pytest.raises(UserError, match="physics mode not available yet"):
        load_executor_factory("cirl_mujoco.sim.no_such_executor:make_executor")


def test_store_keeps_complete_units_and_refuses_another_run(tmp_path):
    run = {"experiment": "e", "seed": 0, "config": {"a": 1}}
    with ResultsStore(tmp_path, run) as store:
        store.append("u1", [{"v": 1.0}, {"v": 0.1 + 0.2}])
    with open(tmp_path / "trials.jsonl", "a") as fh:  # a killed write: half a unit, then a torn line
        fh.write(json.dumps({"unit": "u2", "unit_size": 2, "v": 3.0}) + "\n" + '{"unit": "u2", "uni')
    with ResultsStore(tmp_path, run) as again:
        assert list(again.done) == ["u1"] and again.done["u1"][1]["v"] == 0.1 + 0.2 and again.rows == 2
        assert (tmp_path / "trials.jsonl").read_text().count("\n") == 2
        again.append("u2", [{"v": 3.0}, {"v": 4.0}])
    with ResultsStore(tmp_path, run) as reopened:
        assert list(reopened.done) == ["u1", "u2"]
    with pytest.raises(UserError, match="different run"):
        ResultsStore(tmp_path, {**run, "seed": 1})


def test_an_interrupt_between_a_units_write_and_its_bookkeeping_still_counts_the_unit(tmp_path, monkeypatch):
    """The Ctrl-C message says how many rows were kept: what the file holds, not what `done` knew."""
    run = {"experiment": "e", "seed": 0, "config": {"a": 1}}
    with ResultsStore(tmp_path, run) as store:
        store.append("u1", [{"v": 1.0}])

        def interrupted_fsync(fd):
            raise KeyboardInterrupt

        monkeypatch.setattr(os, "fsync", interrupted_fsync)
        with pytest.raises(KeyboardInterrupt):
            store.append("u2", [{"v": 2.0}, {"v": 3.0}])
        assert store.rows == 1 and store.kept == 3


def test_a_store_in_use_is_refused_with_its_holder_named(tmp_path):
    run = {"experiment": "e", "seed": 0, "config": {"a": 1}}
    with ResultsStore(tmp_path / "s", run) as store:
        store.append("u1", [{"v": 1.0}])
        with pytest.raises(UserError, match=rf"s is in use by another run \(pid {os.getpid()}: "):
            ResultsStore(tmp_path / "s", run)
    assert not list(tmp_path.glob(".*.lock"))  # released and removed
    with ResultsStore(tmp_path / "s", run) as again:
        assert again.rows == 1  # the refused run discarded nothing


RESUMABLE = [
    "experiment",
    "instructive-vs-expert",
    "--samples",
    "150",
    "--features",
    "2",
    "--seed",
    "3",
    "--set",
    "instructive.validation_samples=50",
    "--set",
    "instructive.eta_grid=[0.0, 1.0]",
]


def _cli(*args, **kwargs):
    code = "import sys; from cirl_mujoco.cli import main; sys.exit(main(sys.argv[1:]))"
    return subprocess.Popen(
        [sys.executable, "-c", code, *args], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, **kwargs
    )


def test_a_killed_run_resumes_without_redoing_units_and_matches_an_uninterrupted_one(tmp_path):
    killed, whole = tmp_path / "killed", tmp_path / "whole"
    uninterrupted = _cli(*RESUMABLE, "--out", str(whole), "--workers", "2")
    proc = _cli(*RESUMABLE, "--out", str(killed))
    rows = killed / "trials.jsonl"
    deadline = time.monotonic() + 60
    while not (rows.exists() and rows.read_text().count("\n") >= 1) and time.monotonic() < deadline:
        time.sleep(0.005)
    assert proc.poll() is None, "the run finished before it could be killed"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    before = rows.read_text().splitlines()
    units_before = {json.loads(line)["unit"] for line in before if line.endswith("}")}
    assert units_before and not (killed / "instructive-vs-expert.json").exists()

    assert _cli(*RESUMABLE, "--out", str(killed)).wait() == 0
    after = rows.read_text().splitlines()
    assert len(units_before) < len({json.loads(line)["unit"] for line in after})  # killed part-way
    complete = [line for line in before if json.loads(line)["unit"] in units_before]
    assert after[: len(complete)] == complete  # finished units kept as they were, not recomputed
    assert len(after) == len(set(after)) == 150 * 2 + 50 * 2 + 50  # expert, instructive, CV (2 η), gap

    assert uninterrupted.wait() == 0
    resumed, fresh = (json.loads((d / "instructive-vs-expert.json").read_text()) for d in (killed, whole))
    assert resumed["command"] != fresh["command"]  # --out and --workers differ: the results may not
    assert comparable(resumed) == comparable(fresh)


def test_instructive_vs_expert_in_physics(tmp_path, capsys):
    """--physics: every trial's demonstration and deployment run in MuJoCo, and what R learned from is
    the path physics realized (here, with every move ok, the planned one)."""
    out = tmp_path / "phys"
    args = ["instructive-vs-expert", "--samples", "2", "--features", "2", "3", "--physics", "--eta", "1.0"]
    code, _ = _run(capsys, *args, "--out", str(out), "--seed", "2", *SMALL)
    assert code == 0
    result = json.loads((out / "instructive-vs-expert.json").read_text())
    assert result["config"]["physics"] is True
    for c in result["conditions"]:
        assert c["n"] == 2 and c["failed_moves"] == 0
        assert c["executed_deploy_regret"]["mean"] >= -0.05  # physical positions, near the abstract optimum
    rows = [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()]
    test_rows = [r for row in rows for r in row.get("rows", [row]) if r.get("stream") == "test"]
    assert test_rows and all(r["physics_failures"] == 0 and r["planned_demo"] == r["demo"] for r in test_rows)


def _synthetic_frame(seed=0, n=60):
    """Experiment 1's frame with known effects: the expert's error grows with k faster than the
    instructive human's, so the absolute gap grows with k and the relative gap shrinks."""
    rng = np.random.default_rng(seed)
    records = []
    for k in (3, 6, 10):
        for i in range(n):
            base = rng.exponential(1.0)
            values = {"expert": k * (1.0 + 0.1 * base), "instructive": 0.2 * k + 0.02 * k * k + 0.1 * base}
            for human, v in values.items():
                m = v + 0.01 * rng.standard_normal()
                records.append({"subject": f"{k}/{i}", "human": human, "num_features": k, "regret": m, "kl": m,
                                "theta_sq": m, "reward_l2": m, "theta_hat": [1.0] * (k - 1) + [0.5]})
    return pd.DataFrame.from_records(records)


def test_the_slides_claims_get_their_verdicts_from_the_numbers():
    from cirl_mujoco.experiments import experiment1_claims
    from cirl_mujoco.experiments.navigation_experiments import MEASURES, _analysis

    frame = _synthetic_frame()
    analysis = {m: _analysis(frame, m) for m in MEASURES}
    gaps = analysis["kl"]["by_count"]
    assert gaps["3"]["gap"]["absolute"] < gaps["10"]["gap"]["absolute"]
    assert gaps["3"]["gap"]["relative"] > gaps["10"]["gap"]["relative"]
    rows = {c["claim"]: c for c in experiment1_claims.claims(analysis, MEASURES)}
    assert rows["for all measures, for all quantities of RBFs, br outperformed π_E"]["verdict"] == "holds"
    assert rows["F > 962, p < .0001 (kl)"]["verdict"] == "holds"  # a huge, consistent paired effect
    gap_claim = rows["an interaction with the number of RBFs, larger gap with fewer RBFs (kl)"]
    assert gap_claim["verdict"] == "holds in part" and "shrinks with k in relative terms" in gap_claim["why"]
    # the instructive human worse at k = 10: the first claim holds only in part
    worse = frame.assign(kl=np.where((frame["num_features"] == 10) & (frame["human"] == "instructive"),
                                     frame["kl"] * 100, frame["kl"]))
    analysis["kl"] = _analysis(worse, "kl")
    first = experiment1_claims.claims(analysis, MEASURES)[0]
    assert first["verdict"] == "holds in part" and first["why"].endswith("; not in kl k=10")
    diagnostics = experiment1_claims.regret_diagnostics(frame)
    pinned = diagnostics["pinned_at_box"]["share_of_theta_hat_coordinates"]
    assert pinned["expert"] == pytest.approx((2 + 5 + 9) / (3 + 6 + 10), rel=1e-12)  # over every coordinate
    assert diagnostics["ties"]["tied_subjects"] == 0.0
