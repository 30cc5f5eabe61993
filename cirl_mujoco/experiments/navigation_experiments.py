"""The paper's navigation experiments (docs/theory.md §8), each a function of one config dict.

figure0                the ground-truth reward, the expert demonstration on the reward R infers
                       from it, the instructive demonstration on the reward R infers from that one;
instructive-vs-expert  Experiment 1: both human models on the same θ_GT for each feature count,
                       three measures, mixed ANOVA and Tukey HSD;
lambda-sweep           Experiment 2: the instructive human's regret as R's assumed λ varies.

Every run keeps its rows in a `ResultsStore` under its output folder, so a killed run restarted on
the same folder resumes, and writes <name>.json (atomically) and <name>.png beside run.json. η is
cross-validated on validation trials (a separate seed stream from the test trials) by the mean
regret over its grid, per feature count and λ, on the abstract game: H settles η before playing.
"""

from __future__ import annotations

import hashlib
import json
import sys
from functools import partial
from pathlib import Path

import numpy as np
import pandas as pd

from cirl_mujoco.domains.goal_reaching.navigation import NavigationGame
from cirl_mujoco.errors import Interrupted
from cirl_mujoco.experiments import experiment1_claims, factorial_stats, navigation_plots, navigation_units
from cirl_mujoco.experiments.navigation_units import Unit, chunked
from cirl_mujoco.experiments.results_store import ResultsStore
from cirl_mujoco.experiments.runner import Runner
from cirl_mujoco.results import stamp, write_json

EXPERIMENTS = ("figure0", "instructive-vs-expert", "lambda-sweep")
CHUNK_SIZE = 50
# Regret, KL, the paper's squared parameter distance ‖θ_GT − θ̂‖², and the reward map's ℓ2 (kept: a
# distance between reward maps over the grid, not the paper's measure; core/metrics.py).
MEASURES = ("regret", "kl", "theta_sq", "reward_l2")
DEFAULT_LAMBDAS = [float(x) for x in np.logspace(-3, 1, 9)]


def experiment_config(
    name: str,
    task_name: str,
    task_config: dict,
    seed: int,
    samples: int,
    features: list[int],
    eta: float | None = None,
    physics: bool = False,
    lambdas: list[float] | None = None,
) -> dict:
    """Everything a run's results depend on; stored with them and compared on resume."""
    config = {
        "experiment": name,
        "task": task_name,
        "task_config": task_config,
        "seed": seed,
        "samples": samples,
        "features": list(features),
        "eta": eta,
        "physics": physics,
        "chunk_size": CHUNK_SIZE,
    }
    if name == "lambda-sweep":
        config["lambdas"] = list(lambdas or DEFAULT_LAMBDAS)
    return config


def default_out(config: dict) -> Path:
    """out/<experiment>-<hash of the config>: the same config resumes, a different one starts afresh."""
    digest = hashlib.sha256(json.dumps(config, sort_keys=True).encode()).hexdigest()[:10]
    return Path("out") / f"{config['experiment']}-{digest}"


def run(
    config: dict,
    out: Path,
    workers: int = 1,
    physics: str | None = None,
    executor: str = "local",
    address: str | None = None,
) -> dict:
    """Run (or resume) the experiment into `out`; returns the result also written to <out>/<name>.json.

    `physics` names the PathExecutor factory that plays the trials in MuJoCo (None: on the
    abstraction); `executor` and `address` choose where units run (runner.Runner).

    The plan is fixed up front: the η cross-validation units and every unit that does not depend on η
    run first (in one stage, keeping every worker busy), then the units played at the chosen η. A
    Ctrl-C raises `Interrupted` saying how many trial rows the folder kept.
    """
    name = config["experiment"]
    units_of, result_of = _EXPERIMENTS[name]
    settings = _settings(config)
    validation = _validation_units(config, settings)
    # Unit sizes do not depend on η's value, so any η plans the second stage's size.
    planned = units_of(config, {s: 0.0 for s in settings}, physics)
    total = sum(u.size for us in validation.values() for u in us) + sum(u.size for u in planned)
    run_info = {"experiment": name, "seed": config["seed"], "config": config}
    with ResultsStore(out, run_info) as store:
        if store.done:
            print(f"resuming {out}: found {store.rows} of {total} trial rows done", file=sys.stderr)
        try:
            execute = navigation_units.executor(config["task_config"], config["seed"])
            prepare = partial(navigation_units.prepare, config["task_config"])
            with Runner(store, workers, total, execute, prepare, executor, address) as runner:
                first = [u for us in validation.values() for u in us] + [u for u in planned if not u.etas]
                rows = runner.run(first, "cross-validating η" if validation else "trials")
                etas = _chosen_etas(config, settings, validation, rows)
                units = units_of(config, {s: etas[s]["eta"] for s in settings}, physics)
                runner.run(units, "trials")
            result = stamp(result_of(config, store, etas, units), config, config["seed"])
            write_json(out / f"{name}.json", result)
        except KeyboardInterrupt:
            raise Interrupted(
                f"kept {store.kept} of {total} trial rows in {out}; rerun the same command to resume"
            ) from None
    return result


def _settings(config: dict) -> list[tuple[int, float]]:
    """The (k, λ) pairs an experiment needs an η for."""
    if config["experiment"] == "lambda-sweep":
        return [(k, float(lam)) for k in config["features"] for lam in config["lambdas"]]
    return [(k, float(config["task_config"]["rationality"])) for k in config["features"]]


def _validation_units(config: dict, settings) -> dict:
    """The cross-validation units per (k, λ): every η of the grid on the validation stream (none when
    η is fixed by --eta)."""
    if config["eta"] is not None:
        return {}
    inst = config["task_config"]["instructive"]
    return {
        s: chunked("play", "validation", "instructive", *s, inst["eta_grid"], inst["validation_samples"],
                   config["chunk_size"])
        for s in settings
    }


def _chosen_etas(config: dict, settings, validation: dict, rows: dict) -> dict:
    """η per (k, λ): the fixed --eta, or the grid value of least mean validation regret."""
    if not validation:
        return {s: {"eta": config["eta"], "source": "fixed"} for s in settings}
    task = config["task_config"]
    chosen = {}
    for s, us in validation.items():
        curve = []
        for eta in task["instructive"]["eta_grid"]:
            regrets = [r["regret"] for u in us for r in rows[u.uid] if r["eta"] == float(eta)]
            curve.append({"eta": float(eta), **_prefixed("regret", factorial_stats.mean_sem(regrets))})
        best = min(curve, key=lambda c: c["regret_mean"])  # first (smallest η) among equal means
        chosen[s] = {
            "eta": best["eta"],
            "source": "cross-validation",
            "validation_samples": task["instructive"]["validation_samples"],
            "curve": curve,
        }
    return chosen


def _prefixed(prefix: str, stats: dict) -> dict:
    return {f"{prefix}_{k}": v for k, v in stats.items()}


def _test_units(config, human, k, lam, etas, executor) -> list[Unit]:
    return chunked("play", "test", human, k, lam, etas, config["samples"], config["chunk_size"], executor)


def _instructive_vs_expert_units(config: dict, etas: dict, executor: str | None) -> list[Unit]:
    """Per k: the beam-vs-exact gap units (exact search only; the slowest, so first), the instructive
    test units at the chosen η, and the expert's test units (no η)."""
    task, lam = config["task_config"], float(config["task_config"]["rationality"])
    n_val = task["instructive"]["validation_samples"]
    units = []
    if task["instructive"]["search"] == "exact":
        for k in config["features"]:
            units += chunked("gap", "validation", "instructive", k, lam, (etas[(k, lam)],), n_val, config["chunk_size"])
    for k in config["features"]:
        units += _test_units(config, "instructive", k, lam, (etas[(k, lam)],), executor)
    for k in config["features"]:
        units += _test_units(config, "expert", k, lam, (), executor)
    return units


def _instructive_vs_expert(config: dict, store: ResultsStore, etas: dict, units: list[Unit]) -> dict:
    task, ks = config["task_config"], config["features"]
    lam = float(task["rationality"])
    records = []
    for k in ks:
        for human in ("expert", "instructive"):
            mine = [u for u in units if u.kind == "play" and u.human == human and u.num_features == k]
            for r in (r for u in mine for r in store.done[u.uid]):
                records.append(
                    {"subject": f"{k}/{r['index']}", "human": human, "num_features": k}
                    | {m: r[m] for m in MEASURES}
                    | {"theta_hat": r["theta_hat"], "deploy_regret": r["deploy_regret"],
                       "physics_failures": r.get("physics_failures", 0)}
                )
    frame = pd.DataFrame.from_records(records)
    conditions = []
    for k in ks:
        for human in ("expert", "instructive"):
            part = frame[(frame["num_features"] == k) & (frame["human"] == human)]
            conditions.append(
                {
                    "human": human,
                    "num_features": k,
                    "n": len(part),
                    **{m: factorial_stats.mean_sem(part[m]) for m in MEASURES},
                }
                | (_physics_summary(part) if config["physics"] else {})
            )
    gaps = {k: [r for u in units if u.kind == "gap" and u.num_features == k for r in store.done[u.uid]] for k in ks}
    analysis = {m: _analysis(frame, m) for m in MEASURES}
    result = {
        "conditions": conditions,
        "anova": analysis,
        "claims": experiment1_claims.claims(analysis, MEASURES),
        "regret_diagnostics": experiment1_claims.regret_diagnostics(frame),
        "tukey": {m: factorial_stats.tukey(frame, m) for m in MEASURES},
        "eta": {str(k): etas[(k, lam)]["eta"] for k in ks},
        "eta_selection": {str(k): etas[(k, lam)] for k in ks},
        "search_gap": {str(k): _gap_summary(task, rows) for k, rows in gaps.items() if rows},
        "config": config,
    }
    navigation_plots.measure_bars(conditions, store.directory / "instructive-vs-expert.png")
    return result


def _analysis(frame: pd.DataFrame, measure: str) -> dict:
    """The human effect on `measure` pooled over k (the mixed ANOVA) and per k (F, p and the gap,
    absolute and relative), the interaction in absolute and relative terms, and the gaps' slopes."""
    by_count = factorial_stats.human_effect_by_count(frame, measure)
    gaps = factorial_stats.gaps(frame, measure)
    multiple = frame["num_features"].nunique() > 1
    pooled = factorial_stats.anova(frame, measure)
    return {
        "pooled": pooled,
        "by_count": {k: {**effect, "gap": gaps[k]} for k, effect in by_count.items()},
        "interaction": {
            "absolute": {key: pooled[key] for key in ("interaction_F", "interaction_p")},
            "relative": factorial_stats.relative_interaction(frame, measure) if multiple
            else {"interaction_F": None, "interaction_p": None},
        },
        "gap_trend": {key: factorial_stats.trend(gaps, key) for key in ("absolute", "relative")},
    }


def _physics_summary(part: pd.DataFrame) -> dict:
    """Under --physics: the regret of R's deployment as the arm executed it from the trial's start,
    and how many moves (demonstration and deployment) ended in a status other than ok."""
    return {
        "executed_deploy_regret": factorial_stats.mean_sem(part["deploy_regret"]),
        "failed_moves": int(part["physics_failures"].sum()),
    }


def _gap_summary(task: dict, rows: list[dict]) -> dict:
    """How far the beam search falls short of the exact instructive argmax (objective units)."""
    gap = np.array([r["exact_objective"] - r["beam_objective"] for r in rows])
    return {
        "horizon": task["learning_steps"],
        "beam_width": task["instructive"]["beam_width"],
        "eta": rows[0]["eta"],
        "n": len(rows),
        "mean_gap": float(gap.mean()),
        "max_gap": float(gap.max()),
        "exact_match_rate": float(np.mean(np.abs(gap) <= 1e-9)),
    }


def _lambda_sweep_units(config: dict, etas: dict, executor: str | None) -> list[Unit]:
    return [u for s, eta in etas.items() for u in _test_units(config, "instructive", *s, (eta,), executor)]


def _lambda_sweep(config: dict, store: ResultsStore, etas: dict, units: list[Unit]) -> dict:
    points = []
    for (k, lam), chosen in etas.items():
        mine = [u for u in units if (u.num_features, u.rationality) == (k, lam)]
        regrets = [r["regret"] for u in mine for r in store.done[u.uid]]
        points.append(
            {
                "lambda": lam,
                "num_features": k,
                "eta": chosen["eta"],
                "n": len(regrets),
                **_prefixed("regret", factorial_stats.mean_sem(regrets)),
            }
        )
    navigation_plots.lambda_curve(points, store.directory / "lambda-sweep.png")
    return {
        "points": points,
        "eta_selection": {f"{k}/{lam!r}": chosen for (k, lam), chosen in etas.items()},
        "config": config,
    }


def _figure0_units(config: dict, etas: dict, executor: str | None) -> list[Unit]:
    """The figure's one trial, played by the expert and by the instructive human at its η."""
    ((k, lam), eta), = etas.items()
    return [
        Unit("play", "figure", human, k, lam, human_etas, 0, 1, executor)
        for human, human_etas in (("expert", ()), ("instructive", (eta,)))
    ]


def _figure0(config: dict, store: ResultsStore, etas: dict, units: list[Unit]) -> dict:
    task, (k,) = config["task_config"], config["features"]
    ((_, eta),) = etas.items()
    game = NavigationGame.from_config(task)
    figure = {unit.human: store.done[unit.uid][0] for unit in units}
    trial = game.sample_trial(k, "figure", 0, config["seed"])
    theta_text = ", ".join(f"{x:+.2f}" for x in trial.theta)
    panels = [
        {
            "title": f"ground truth θ = ({theta_text})",
            "reward": game.reward_map(trial.centres, trial.theta),
            "path": None,
        }
    ]
    for human, label in (("expert", "expert"), ("instructive", f"instructive (η = {eta['eta']:g})")):
        row = figure[human]
        panels.append(
            {
                "title": f"{label} demonstration on inferred reward",
                "reward": game.reward_map(trial.centres, np.asarray(row["theta_hat"])),
                "path": row["demo"],
            }
        )
    navigation_plots.reward_panels(panels, trial.centres, game.positions, store.directory / "figure0.png")
    keep = ("demo", "theta_hat", *MEASURES, "irl_iterations")
    return {
        "theta": trial.theta.tolist(),
        "centres": trial.centres.tolist(),
        "eta": eta["eta"],
        "eta_selection": eta,
        **{human: {key: figure[human][key] for key in keep} for human in figure},
        "config": config,
    }


# Each experiment: (its units given η per (k, λ), its result from the completed store).
_EXPERIMENTS = {
    "figure0": (_figure0_units, _figure0),
    "instructive-vs-expert": (_instructive_vs_expert_units, _instructive_vs_expert),
    "lambda-sweep": (_lambda_sweep_units, _lambda_sweep),
}


def summary(result: dict) -> str:
    """A few lines for the terminal: the headline numbers of the result."""
    name = result["config"]["experiment"]
    if name == "figure0":
        lines = [f"figure0: θ = {np.round(result['theta'], 3).tolist()}, η = {result['eta']:g}"]
        for human in ("expert", "instructive"):
            r = result[human]
            lines.append(
                f"  {human:<11} θ̂ = {np.round(r['theta_hat'], 3).tolist()}  regret {r['regret']:.4f}"
            )
        return "\n".join(lines)
    if name == "lambda-sweep":
        return "\n".join(
            ["lambda-sweep: instructive regret by λ"]
            + [
                f"  k={p['num_features']:<3} λ={p['lambda']:<9.4g} η={p['eta']:<6g} regret "
                f"{p['regret_mean']:.4f} ± {p['regret_sem'] or 0:.4f}"
                for p in result["points"]
            ]
        )
    lines = ["instructive-vs-expert (mean ± SEM)"]
    for c in result["conditions"]:
        cells = "  ".join(f"{m} {c[m]['mean']:.4f} ± {c[m]['sem'] or 0:.4f}" for m in MEASURES)
        lines.append(f"  {c['human']:<11} k={c['num_features']:<3} n={c['n']:<4} {cells}")
    for m in MEASURES:
        a = result["anova"][m]["pooled"]
        lines.append(
            f"  ANOVA {m}: human F={_g(a['human_F'])}, p={_g(a['human_p'])}; "
            f"interaction F={_g(a['interaction_F'])}, p={_g(a['interaction_p'])}"
        )
    lines.append(f"  η: {result['eta']}")
    lines += [f"  claim: {c['claim']}: {c['verdict']} ({c['why']})" for c in result["claims"]]
    return "\n".join(lines)


def _g(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.3g}"
