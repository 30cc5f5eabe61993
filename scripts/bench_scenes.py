"""Wall-clock figures of the kitchen and goal-reaching scenes: `python scripts/bench_scenes.py [--json]`.

Kitchen: for 2, 4 and 7 ingredients (3 units per bin, seed 0, nominal randomization; --no-sleep
turns MuJoCo's island sleeping off to show what it saves), build time, then 6 alternating add
actions (H, R, H, ...) cycling over the ingredients; per actor the mean and max wall seconds per
add and the mean simulated seconds, and the largest deviation of the Jaco's tool point from its
straight Cartesian segments. Reach: the default 10 x 10 grid, build time, then `episodes` 16-move
episodes (start at the middle cell, 8 moves; start at a corner, 8 moves), wall per move and per
episode. Every status must be ok, otherwise the figures are refused (a failed run is not a timing).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from cirl_mujoco.domains.goal_reaching.scene import build_reach_scene, default_reach_config, move_plan, start_plan
from cirl_mujoco.domains.kitchen.scene import add_plan, build_kitchen_scene, default_kitchen_config, pot_contents
from cirl_mujoco.sim.executor import Executor
from cirl_mujoco.sim.randomization import HandNoise, Perception, Ranges, stream

_LEARNING = [(5, 5), (6, 5), (6, 6), (7, 6), (7, 7), (7, 8), (6, 8), (5, 8), (5, 9)]
_DEPLOYMENT = [(0, 0), (0, 1), (1, 1), (2, 1), (2, 2), (2, 3), (1, 3), (1, 4), (0, 4)]


def _check(result, what: str) -> None:
    if result.status != "ok":
        raise RuntimeError(f"{what}: status {result.status} ({result.detail}); no timing reported")


def kitchen_figures(num_ingredients: int, adds: int = 6, sleep: bool = True) -> dict:
    start = time.perf_counter()
    config = default_kitchen_config()
    config["physics"]["sleep"] = sleep
    scene = build_kitchen_scene(config, num_ingredients, seed=0)
    executor = Executor(scene)
    ranges = Ranges.of(config["randomization"])
    hand, seen = HandNoise(ranges, stream(0, "hand")), Perception(scene, ranges, stream(0, "perception"))
    build = time.perf_counter() - start
    walls = {"human": [], "robot": []}
    sims = {"human": [], "robot": []}
    deviation = 0.0
    for k in range(adds):
        actor = "human" if k % 2 == 0 else "robot"
        ingredient = k % num_ingredients
        result = executor.run(add_plan(scene, actor, ingredient, hand, seen))
        _check(result, f"{actor} add {ingredient}")
        walls[actor].append(result.wall_seconds)
        sims[actor].append(result.sim_seconds)
        deviation = max(deviation, result.max_deviation)
    if int(pot_contents(scene).sum()) != adds:
        raise RuntimeError(f"pot holds {pot_contents(scene).tolist()} after {adds} ok adds")
    return {
        "ingredients": num_ingredients,
        "sleep": sleep,
        "build_and_executor_s": build,
        "max_deviation_m": deviation,
        **{
            f"{actor}_add": {
                "n": len(walls[actor]),
                "wall_mean_s": float(np.mean(walls[actor])),
                "wall_max_s": float(np.max(walls[actor])),
                "sim_mean_s": float(np.mean(sims[actor])),
            }
            for actor in walls
        },
    }


def reach_figures(episodes: int = 5) -> dict:
    start = time.perf_counter()
    scene = build_reach_scene(default_reach_config(centres=[[2, 3], [7, 7], [5, 1]], theta=[0.8, -0.5, 0.1]))
    executor = Executor(scene)
    build = time.perf_counter() - start
    move_walls, move_sims, episode_walls = [], [], []
    for _ in range(episodes):
        executor.reset()
        t0 = time.perf_counter()
        for path, actor in ((_LEARNING, "human"), (_DEPLOYMENT, "robot")):
            _check(executor.run(start_plan(scene, path[0], actor)), f"start at {path[0]}")
            for cell in path[1:]:
                result = executor.run(move_plan(scene, cell, actor))
                _check(result, f"move to {cell}")
                move_walls.append(result.wall_seconds)
                move_sims.append(result.sim_seconds)
        episode_walls.append(time.perf_counter() - t0)
    return {
        "grid": [scene.extra.rows, scene.extra.cols],
        "build_and_executor_s": build,
        "moves": len(move_walls),
        "move_wall_mean_s": float(np.mean(move_walls)),
        "move_wall_max_s": float(np.max(move_walls)),
        "move_sim_mean_s": float(np.mean(move_sims)),
        "episodes": episodes,
        "episode_moves": 2 * (len(_LEARNING) - 1),
        "episode_wall_mean_s": float(np.mean(episode_walls)),
        "episode_wall_max_s": float(np.max(episode_walls)),
    }


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of lines")
    parser.add_argument("--episodes", type=int, default=5)
    parser.add_argument("--no-sleep", action="store_true", help="kitchen without MuJoCo island sleeping")
    args = parser.parse_args(argv)
    figures = {
        "kitchen": [kitchen_figures(n, sleep=not args.no_sleep) for n in (2, 4, 7)],
        "reach": reach_figures(args.episodes),
    }
    if args.json:
        print(json.dumps(figures, indent=1))
    else:
        for k in figures["kitchen"]:
            print(
                f"kitchen {k['ingredients']} ingredients (sleep {'on' if k['sleep'] else 'off'}): "
                f"build {k['build_and_executor_s']:.2f} s; "
                + "; ".join(
                    f"{a} add wall {k[a + '_add']['wall_mean_s']:.3f} s mean / {k[a + '_add']['wall_max_s']:.3f} max"
                    f" ({k[a + '_add']['sim_mean_s']:.1f} sim s, n={k[a + '_add']['n']})"
                    for a in ("human", "robot")
                )
                + f"; tool point off its segment by at most {k['max_deviation_m'] * 1000:.1f} mm"
            )
        r = figures["reach"]
        print(
            f"reach {r['grid'][0]}x{r['grid'][1]}: build {r['build_and_executor_s']:.2f} s; move wall "
            f"{r['move_wall_mean_s'] * 1e3:.1f} ms mean / {r['move_wall_max_s'] * 1e3:.1f} max "
            f"({r['move_sim_mean_s']:.2f} sim s, n={r['moves']}); {r['episode_moves']}-move episode wall "
            f"{r['episode_wall_mean_s']:.3f} s mean / {r['episode_wall_max_s']:.3f} max (n={r['episodes']})"
        )
    return figures


if __name__ == "__main__":
    main()
