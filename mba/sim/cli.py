"""Subcommands of the robot world: ``mba scenarios`` and ``mba world``."""

from __future__ import annotations

import json
from pathlib import Path

from ..errors import MbaError

_FORMATS = (".png", ".svg")


def register(subparsers):
    """Add ``scenarios`` and ``world`` to the ``mba`` command."""
    p = subparsers.add_parser(
        "scenarios", help="list the built-in scenarios",
        description="List the built-in scenarios, one per line: name and description.")
    p.set_defaults(func=cmd_scenarios)

    p = subparsers.add_parser(
        "world", help="draw a scenario (optionally driven by the reference policy)",
        description="Draw a scenario like the paper's Fig. 8, as PNG or SVG (by the file "
                    "name). With --drive, run the hand-coded reference policy in it first "
                    "and draw its track; print the run's metrics.")
    p.add_argument("--scenario", required=True, metavar="NAME|FILE",
                   help="a built-in name (see 'mba scenarios') or a scenario .toml file")
    p.add_argument("--out", required=True, metavar="FILE.png|FILE.svg",
                   help="picture to write (format from the suffix)")
    p.add_argument("--drive", action="store_true",
                   help="run the reference policy for the scenario's task and draw the track")
    p.add_argument("--seed", type=int, default=0, help="world seed for --drive (default 0)")
    p.add_argument("--bump-mode", choices=("backward", "rewind", "none"), default=None,
                   help="what a bump does (default: the scenario's)")
    p.add_argument("--max-steps", type=int, default=None, metavar="N",
                   help="cut the run off after N control cycles (default: the scenario's)")
    p.add_argument("--noise", type=float, default=None, metavar="CM",
                   help="range-finder noise sigma in cm (default: the scenario's)")
    p.add_argument("--gif", default=None, metavar="FILE.gif",
                   help="with --drive: also write an animation of the run")
    p.add_argument("--metrics", default=None, metavar="FILE.json",
                   help="with --drive: also write the run's metrics as JSON")
    p.set_defaults(func=cmd_world)


def cmd_scenarios(args):
    """Print each built-in scenario: name and description."""
    from .scenario import builtin_names, load_scenario

    names = builtin_names()
    width = max(len(n) for n in names)
    for name in names:
        print(f"{name:<{width}}  {load_scenario(name).description}")
    return 0


def cmd_world(args):
    """Draw a scenario, optionally after a reference-policy run."""
    out = Path(args.out)
    if out.suffix.lower() not in _FORMATS:
        raise MbaError(f"--out '{args.out}': unsupported picture format; allowed: a file "
                       f"name ending in {' or '.join(_FORMATS)}")
    if args.gif is not None and Path(args.gif).suffix.lower() != ".gif":
        raise MbaError(f"--gif '{args.gif}': an animation is a GIF; allowed: a file name "
                       "ending in .gif")
    if (args.gif or args.metrics) and not args.drive:
        raise MbaError("--gif and --metrics need --drive (there is no run to show otherwise)")
    if args.max_steps is not None and args.max_steps < 1:
        raise MbaError(f"--max-steps {args.max_steps} is out of range; allowed: >= 1")
    if args.noise is not None and not args.noise >= 0:
        raise MbaError(f"--noise {args.noise} is out of range; allowed: >= 0 (cm)")

    from ..fileio import atomic_write_text
    from .plot import animate_run, plot_run
    from .scenario import load_scenario

    scenario = load_scenario(args.scenario)
    if not args.drive:
        plot_run(scenario, out=out)
        print(f"wrote {out}")
        return 0

    from .reference import ReferencePolicy
    from .sensors import SensorParams
    from .world import World

    sensors = None
    if args.noise is not None:
        sensors = SensorParams(noise_sigma=args.noise, dropout=scenario.dropout)
    world = World(scenario, seed=args.seed, bump_mode=args.bump_mode,
                  max_steps=args.max_steps, sensors=sensors)
    policy = ReferencePolicy(scenario.task)
    info = world.observe()
    while not info.done:
        info = world.step(policy(info))
    metrics = world.metrics()
    plot_run(world=world, out=out)
    print(metrics.summary())
    print(f"wrote {out}")
    if args.gif:
        n = animate_run(args.gif, world)
        print(f"wrote {args.gif} ({n} frames)")
    if args.metrics:
        atomic_write_text(args.metrics, json.dumps(metrics.as_dict(), indent=2) + "\n")
        print(f"wrote {args.metrics}")
    return 0
