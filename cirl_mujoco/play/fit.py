"""`fit-human`: human models fitted to play records, and validated on participants they never saw.

Two models, each per the data's participants and pooled over them (play/models.py, play/bc.py):
  boltzmann  the softmax human's β by maximum likelihood, under the action values that model plays
             a softmax of (agents/finite.softmax_policy): per participant and pooled
  bc         a θ-conditioned behaviour-cloned policy (torch) on the pooled play of one game; each
             participant's own β is reported beside it
Validation is leave-one-participant-out: each participant in turn is held out, every model is
fitted to the others' decisions, and scored on the held-out participant's by negative log-
likelihood per decision and accuracy (play/models.score), beside the uniform, expert and rational
models (the last two ε-noisy, ε fitted to the same training decisions). A model that generalises
to a person it never saw is one that can stand in for people in an evaluation; one fitted and
scored on the same person says little. The table's `mean` weights each held-out participant by
their decisions.
"""

from __future__ import annotations

import numpy as np

from cirl_mujoco.errors import UserError
from cirl_mujoco.play.decisions import REFERENCE_MODELS, Decisions, Games, decisions
from cirl_mujoco.play.models import (
    boltzmann_log_probs,
    fit_beta,
    fit_epsilon,
    score,
    smoothed_log_probs,
)
from cirl_mujoco.play.record import read_play

MODELS = ("boltzmann", "bc")
EXPERIMENT = "fit-human"


def check_device(device: str) -> str:
    """A torch device this machine has (cpu, cuda, cuda:1, ...), or a UserError."""
    import torch

    try:
        where = torch.device(device)
    except (RuntimeError, ValueError):
        raise UserError(f"--device must name a torch device (cpu, cuda, cuda:0, ...), got '{device}'") from None
    if where.type == "cuda" and not (torch.cuda.is_available() and (where.index or 0) < torch.cuda.device_count()):
        raise UserError(f"--device {device}: no such CUDA device here")
    if where.type not in ("cpu", "cuda"):
        raise UserError(f"--device must be cpu or cuda[:N], got '{device}'")
    return device


class _BC:
    """The behaviour-cloned policy's features of every decision, on the one game they share."""

    def __init__(self, d: Decisions, games: Games, device: str, seed: int):
        from cirl_mujoco.play import bc

        if len(d.games) > 1:
            raise UserError("a behaviour-cloned policy is fitted to the play of one game; this play spans "
                            f"{len(d.games)} ({', '.join(g.task for g in d.games)}): fit each apart")
        self.key, self.task = d.games[0], games.task(d.games[0])
        self.bc, self.device, self.seed = bc, device, seed
        self.x = bc.features(self.task.game, d.t, d.s, d.k, d.values)
        self.actions = self.task.game.num_human_actions

    def train(self, mask: np.ndarray, action: np.ndarray):
        return self.bc.BCPolicy.train(self.x[mask], action[mask], self.actions, self.seed, self.device)

    def log_probs(self, policy, mask: np.ndarray) -> np.ndarray:
        return np.log(policy.probs(self.x[mask]))


def _scores(d: Decisions, train: np.ndarray, test: np.ndarray, model: str, bc: _BC | None) -> dict:
    """Every model fitted on `train` decisions, scored on `test` ones."""
    action = d.action
    rows = {}
    beta = fit_beta(d.values[train], action[train])
    boltzmann = {**score(boltzmann_log_probs(d.values[test], beta["beta"]), action[test]), "beta": beta["beta"]}
    if model == "bc":
        rows["bc"] = score(bc.log_probs(bc.train(train, action), test), action[test])
    rows["boltzmann"] = boltzmann
    width = d.values.shape[1]
    rows["uniform"] = score(np.full((int(test.sum()), width), -np.log(width)), action[test])
    for name in REFERENCE_MODELS:
        probs = d.reference[name]
        if isinstance(probs, str):
            rows[name] = {"nll": None, "accuracy": None, "why": probs}
            continue
        epsilon = fit_epsilon(probs[train], action[train])
        rows[name] = {**score(smoothed_log_probs(probs[test], epsilon), action[test]), "epsilon": epsilon}
    return rows


def _validation(d: Decisions, model: str, bc: _BC | None, episodes: dict[str, int]) -> dict:
    """The leave-one-participant-out table (see the module docstring)."""
    protocol = "leave-one-participant-out"
    if len(d.participants) < 2:
        return {"protocol": protocol, "rows": [], "mean": None,
                "note": "one participant: nobody to hold out (leave-one-participant-out needs two or more)"}
    rows = []
    for i, name in enumerate(d.participants):
        test = d.participant == i
        rows.append({"held_out": name, "decisions": int(test.sum()), "episodes": episodes[name],
                     "models": _scores(d, ~test, test, model, bc)})
    total = sum(r["decisions"] for r in rows)
    mean = {}
    for name in rows[0]["models"]:
        if rows[0]["models"][name]["nll"] is None:
            mean[name] = {"nll": None, "accuracy": None, "why": rows[0]["models"][name]["why"]}
            continue
        mean[name] = {m: sum(r["decisions"] * r["models"][name][m] for r in rows) / total for m in ("nll", "accuracy")}
    return {"protocol": protocol, "rows": rows, "mean": mean}


def fit(paths: list[str], model: str, device: str = "cpu", seed: int = 0) -> dict:
    """The fit of `model` to the play files `paths` (see the module docstring): participants,
    pooled, validation, and for bc the network a `fitted:` human plays."""
    if model not in MODELS:
        raise UserError(f"--model must be one of {', '.join(MODELS)}, got '{model}'")
    if model == "bc":
        check_device(device)
    records = read_play(paths)
    if not records:
        raise UserError(f"no episodes in {', '.join(map(str, paths))}")
    games = Games()
    d = decisions(records, games)
    bc = _BC(d, games, device, seed) if model == "bc" else None
    episodes: dict[str, int] = {}
    for _, record in records:
        episodes[record["participant"]] = episodes.get(record["participant"], 0) + 1
    everyone = np.ones(len(d), dtype=bool)
    pooled_bc = bc.train(everyone, d.action) if bc else None

    def fitted(mask: np.ndarray) -> dict:
        beta = fit_beta(d.values[mask], d.action[mask])
        if bc:
            return {**beta, **score(bc.log_probs(pooled_bc, mask), d.action[mask])}
        return {**beta, **score(boltzmann_log_probs(d.values[mask], beta["beta"]), d.action[mask])}

    participants = {}
    for i, name in enumerate(d.participants):
        mask = d.participant == i
        participants[name] = {**fitted(mask), "episodes": episodes[name], "decisions": int(mask.sum())}
    pooled = {**fitted(everyone), "episodes": len(records), "decisions": len(d)}
    if bc:
        from cirl_mujoco.play.bc import game_shape
        from cirl_mujoco.play.record import spec_hash

        pooled["network"] = {"task": bc.key.task, "spec_hash": spec_hash(bc.task.config),
                             "shape": game_shape(bc.task.game), **pooled_bc.to_json()}
    return {
        "experiment": EXPERIMENT,
        "model": model,
        "data": [str(p) for p in paths],
        "tasks": sorted({g.task for g in d.games}),
        "participants": participants,
        "pooled": pooled,
        "validation": _validation(d, model, bc, episodes),
    }


def format_fit(result: dict) -> str:
    """The fit as a few lines of text: β per participant, then the held-out table."""
    lines = [f"{result['model']} fitted to {result['pooled']['episodes']} episodes "
             f"({result['pooled']['decisions']} decisions of H) of {', '.join(result['tasks'])}:"]

    def beta(entry) -> str:
        se = "" if entry["beta_se"] is None else f" ± {entry['beta_se']:.3g}"
        bound = f" (at the {entry['at_bound']} bound)" if entry["at_bound"] else ""
        return f"β = {entry['beta']:.4g}{se}{bound}"

    for name, entry in [*result["participants"].items(), ("pooled", result["pooled"])]:
        lines.append(f"  {name:<24} {beta(entry):<36} nll {entry['nll']:.4f}  accuracy {entry['accuracy']:.3f}  "
                     f"({entry['episodes']} episodes)")
    validation = result["validation"]
    if validation["mean"] is None:
        lines.append(f"validation: {validation['note']}")
        return "\n".join(lines)
    lines.append("held out, leave-one-participant-out (nll per decision / accuracy):")
    names = list(validation["mean"])
    lines.append("  " + f"{'participant':<24}" + "".join(f"{n:>20}" for n in names))

    def cell(figure) -> str:
        return f"{'n/a':>20}" if figure["nll"] is None else f"{figure['nll']:>11.4f} / {figure['accuracy']:.3f}"

    for row in validation["rows"]:
        lines.append("  " + f"{row['held_out']:<24}" + "".join(cell(row["models"][n]) for n in names))
    lines.append("  " + f"{'mean':<24}" + "".join(cell(validation["mean"][n]) for n in names))
    for name in names:
        if validation["mean"][name]["nll"] is None:
            lines.append(f"  {name}: {validation['mean'][name]['why']}")
    return "\n".join(lines)
