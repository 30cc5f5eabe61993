"""H's decisions in play records, on the finite games they were played on: what human models are
fitted to and scored on.

A decision is one step of one episode at which H's choice mattered: the step's abstract state was
read back (not null) and H's full-information action values max_{a_R} Q*_t(s, ·, a_R; θ) — the
values the softmax (Boltzmann) human model plays a softmax of (agents/finite.softmax_policy) — are
not all equal. A step where every action of H is worth the same (in a turn-taking kitchen, R's
turn) tells nothing about how H chooses and is left out of every fit and every score.

Each record is checked against the game it names: the task is rebuilt from its name and overrides,
and its resolved spec must hash to the record's `spec_hash` (else the game has changed since the
play, and fitting it to today's game would be fitting the wrong values); its θ, states and actions
must lie in that game. A record that fails is one line naming its file and line.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from cirl_mujoco.errors import UserError
from cirl_mujoco.play.record import spec_hash


@dataclass(frozen=True)
class GameKey:
    """Which game a record was played on: task name and overrides (as canonical JSON)."""

    task: str
    overrides: str


@dataclass
class Decisions:
    """Decisions as parallel arrays (one entry per decision): the step t, state s, θ index k, H's
    chosen action, the participant's index into `participants`, the episode's index into
    `episodes` ("file:line" of its record), and `values`: H's full-information action values at
    the decision scaled to [−1, 0] by their spread ((v − max v) / (max v − min v)), so the softmax
    model's P(a) ∝ exp(β · values[a]). `game` is the one game they were all played on, or None
    where the records span several (fine for β, which means the same on every game). `reference`
    holds, for each reference human model (REFERENCE_MODELS), its P(a_H) at every decision as it
    would have played the episode (replayed through the record's observations), or the one-line
    reason it cannot play one of the games."""

    t: np.ndarray
    s: np.ndarray
    k: np.ndarray
    action: np.ndarray
    participant: np.ndarray
    episode: np.ndarray
    values: np.ndarray
    participants: list[str]
    episodes: list[str]
    games: list[GameKey]
    game_of_episode: np.ndarray
    reference: dict

    def __len__(self) -> int:
        return int(self.action.size)

    def subset(self, mask: np.ndarray) -> Decisions:
        fields = ("t", "s", "k", "action", "participant", "episode", "values")
        reference = {m: p if isinstance(p, str) else p[mask] for m, p in self.reference.items()}
        return Decisions(**{f: getattr(self, f)[mask] for f in fields}, participants=self.participants,
                         episodes=self.episodes, games=self.games, game_of_episode=self.game_of_episode,
                         reference=reference)

    def episodes_of(self, participant: int) -> int:
        """How many episodes of `participant` hold at least one decision."""
        return int(np.unique(self.episode[self.participant == participant]).size)


class Games:
    """Each record's task, rebuilt once per (task, overrides), with its spec hash checked."""

    def __init__(self):
        self._tasks: dict[GameKey, object] = {}

    def task(self, key: GameKey):
        if key not in self._tasks:
            from cirl_mujoco.domains import registry

            self._tasks[key] = registry.load(key.task, seed=0, overrides=json.loads(key.overrides))
        return self._tasks[key]

    def check(self, where: str, record: dict):
        """The task a record was played on, or a UserError naming `where` (file:line)."""
        if record["family"] != "finite":
            raise UserError(f"{where}: {record['task']} is goal reaching play; fit-human fits play of finite games "
                            "(office supplies, ChefWorld) for now")
        key = GameKey(record["task"], json.dumps(record["overrides"], sort_keys=True))
        try:
            task = self.task(key)
        except UserError as err:
            raise UserError(f"{where}: {err}") from None
        if spec_hash(task.config) != record["spec_hash"]:
            raise UserError(f"{where}: {record['task']}'s spec has changed since this episode was played "
                            f"(spec hash {spec_hash(task.config)[:12]}…, the record's {record['spec_hash'][:12]}…)")
        game = task.game
        names = {"human_actions": list(game.human_action_names), "robot_actions": list(game.robot_action_names)}
        if record["names"] != names:
            raise UserError(f"{where}: its action names are not {record['task']}'s")
        if not record["theta_index"] < game.num_theta:
            raise UserError(f"{where}: theta_index {record['theta_index']} is past the game's {game.num_theta} θ")
        if len(record["steps"]) > game.horizon:
            raise UserError(f"{where}: {len(record['steps'])} steps, past the game's horizon {game.horizon}")
        for step in record["steps"]:
            state = step["observation"]["state"]
            if state is not None and state >= game.num_states:
                raise UserError(f"{where}: step {step['t']}'s state {state} is past the game's {game.num_states}")
        return key, task


def scaled_values(game, t: int, s: int, k: int) -> np.ndarray:
    """H's full-information action values at (t, s, θ_k), scaled by their spread to [−1, 0] (all
    zeros where they tie): what agents/finite.softmax_over_range exponentiates."""
    from cirl_mujoco.agents.finite import shared_full_information_q

    values = shared_full_information_q(game)[t][s, :, :, k].max(axis=1)
    spread = values.max() - values.min()
    return (values - values.max()) / spread if spread > 0 else np.zeros_like(values)


# The human models every fit is scored against: the expert (the full-information optimum, ignoring
# what R learns) and the rational teacher (the CIRL coordination optimum's π_H). Uniform needs no replay.
REFERENCE_MODELS = ("expert", "rational")


def _replayed(model: str, task, record: dict) -> list[np.ndarray]:
    """P(a_H) of human model `model` at each step of `record`, fed the record's observations in
    order (so a model that tracks R's belief tracks it as it would have in that episode)."""
    from cirl_mujoco.agents.protocol import Observation
    from cirl_mujoco.agents.registry import make_human

    human = make_human(model, family="finite")
    human.reset(task.human_info(0, record["theta_index"]))
    probs = []
    for step in record["steps"]:
        seen = step["observation"]
        probs.append(np.asarray(human.distribution(Observation(step["t"], seen["state"], seen["human_action"],
                                                               seen["robot_action"])), dtype=np.float64))
    return probs


def decisions(records: list[tuple[str, dict]], games: Games | None = None,
              references: tuple[str, ...] = REFERENCE_MODELS) -> Decisions:
    """The decisions of `records` (("file:line", record) from play.record.read_play), with the
    `references` models' P(a_H) at each; a UserError where a record does not fit its game or none
    holds a decision."""
    games = games or Games()
    reference: dict[str, list | str] = {m: [] for m in references}
    participants: dict[str, int] = {}
    keys: dict[GameKey, int] = {}
    columns: dict[str, list] = {c: [] for c in ("t", "s", "k", "action", "participant", "episode", "values")}
    episodes, game_of_episode = [], []
    for where, record in records:
        key, task = games.check(where, record)
        game = task.game
        p = participants.setdefault(record["participant"], len(participants))
        e = len(episodes)
        episodes.append(where)
        game_of_episode.append(keys.setdefault(key, len(keys)))
        k = record["theta_index"]
        replays = {}
        for model in references:
            if isinstance(reference[model], str):
                continue
            try:
                replays[model] = _replayed(model, task, record)
            except UserError as err:
                reference[model] = f"{model} cannot play {record['task']}: {' '.join(str(err).split())}"
        for step in record["steps"]:
            s = step["observation"]["state"]
            if s is None:
                continue
            values = scaled_values(game, step["t"], s, k)
            if not values.any():
                continue
            for model, probs in replays.items():
                if not isinstance(reference[model], str):
                    reference[model].append(probs[step["t"]])
            for column, value in zip(("t", "s", "k", "action", "participant", "episode", "values"),
                                     (step["t"], s, k, step["human_action"], p, e, values), strict=True):
                columns[column].append(value)
    if not columns["t"]:
        raise UserError("the play holds no decision of H's (no step where H's actions differ in value)")
    widths = {len(v) for v in columns["values"]}
    if len(widths) > 1:
        raise UserError("the play spans games with different numbers of human actions; fit them apart")
    return Decisions(
        **{c: np.asarray(v, dtype=np.int64) for c, v in columns.items() if c != "values"},
        values=np.asarray(columns["values"], dtype=np.float64),
        participants=list(participants), episodes=episodes, games=list(keys),
        game_of_episode=np.asarray(game_of_episode, dtype=np.int64),
        reference={m: p if isinstance(p, str) else np.asarray(p, dtype=np.float64) for m, p in reference.items()},
    )
