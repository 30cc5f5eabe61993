"""`cirl-mujoco fit-human --data FILE... --model boltzmann|bc --json OUT`: human models fitted to
play records (play/fit.py). OUT is itself a human model: `--human fitted:OUT`."""

from __future__ import annotations


def register(subparsers) -> None:
    p = subparsers.add_parser("fit-human", help="fit human models to play records, validated on held-out participants")
    p.add_argument("--data", nargs="+", required=True, metavar="FILE", help="play record files (docs/play-format.md)")
    p.add_argument("--model", default="boltzmann", help="boltzmann (β by maximum likelihood, default) or bc (torch)")
    p.add_argument("--device", default="cpu", help="torch device for bc's training (default cpu)")
    p.add_argument("--seed", type=int, default=0, help="seed of bc's initialisation (default 0)")
    p.add_argument("--json", metavar="OUT", required=True, help="write the fit here; `--human fitted:OUT` plays it")
    p.set_defaults(func=run)


def run(args) -> int:
    from cirl_mujoco.play.fit import fit, format_fit
    from cirl_mujoco.results import stamp, write_json

    result = fit(args.data, args.model, args.device, args.seed)
    config = {"data": result["data"], "model": args.model, "device": args.device}
    write_json(args.json, stamp(result, config, args.seed))
    print(format_fit(result))
    print(f"fit: {args.json}  (play it with --human fitted:{args.json})")
    return 0
