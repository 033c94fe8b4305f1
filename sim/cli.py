"""The ``mba`` command: one entry point, one subcommand per job.

Subcommands live with the work they do: ``hdl.flow.cli`` (``verilog``, ``synth``,
``build``, ``regmap``), ``sim.cosim.cli`` (``decode``, ``demo``) and this module,
the top of the house (``scenarios``, ``world``, ``train``, ``run``). Every user error
(:class:`hdl.contract.errors.MbaError` from the decoder, the firmware and the
co-simulation, :class:`sim.world.errors.WorldError` from the world) becomes one line,
``mba: error: ...``, and exit status 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from importlib.metadata import version
from pathlib import Path

from hdl.flow import cli as hdl_cli
from hdl.contract.bridge import DEFAULT_BAUD
from hdl.contract.errors import MbaError
from hdl.contract.fileio import (FORCE_HELP, GIF, PICTURE, PNG, WAVES, check_output_dir,
                                 check_overwrite, json_kind, lines_kind)
from .cosim import cli as cosim_cli
from .cosim.runner import add_sim_verilog_option
from . import schema_cli
from .world.errors import WorldError

#: What the command turns into one error line.
USER_ERRORS = (MbaError, WorldError)

#: What ``mba world --metrics`` writes (:meth:`sim.world.metrics.RunMetrics.as_dict`).
METRICS_JSON = json_kind("a run's metrics JSON (mba world --metrics)", lambda d: isinstance(
    d, dict) and {"scenario", "reached_goal", "steps", "bumps", "path_length"} <= d.keys())
#: ``summary.json`` of ``mba run`` (:func:`sim.loop.run_with_agent`).
RUN_SUMMARY = json_kind("a run summary JSON (summary.json of mba run)", lambda d: isinstance(
    d, dict) and {"scenario", "backend", "steps", "decoder_trace_sha256"} <= d.keys())
#: ``trace.csv`` of ``mba run`` (:func:`sim.loop.trace_csv`): its header row.
TRACE_CSV = lines_kind("a run trace CSV (trace.csv of mba run)", lambda line: True,
                       first=lambda line: line.startswith("step,x_cm,y_cm,heading_deg,"))


def build_parser():
    parser = argparse.ArgumentParser(
        prog="mba",
        description="Modular Behavioral Agent: ARM decoder RTL, firmware, robot world.")
    parser.add_argument("--version", action="version", version=f"mba {version('mba')}",
                        help="print the installed version (mba X.Y.Z) and exit")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    cosim_cli.register(sub)
    hdl_cli.register(sub, agent_coprocessor=_agent_coprocessor, agent_help=AGENT_HELP)
    register(sub)
    schema_cli.register(sub)
    return parser


AGENT_HELP = ("the agent: a built-in declaration (mba, the paper's five modules) or an agent "
              "declaration file (.toml, docs/agents.md)")


def _agent_option(p, default_text):
    p.add_argument("--agent", default=None, metavar="NAME|FILE",
                   help=f"{AGENT_HELP}; default {default_text}")


def _agent_coprocessor(agent, config):
    """The coprocessor of an agent (``mba verilog``, ``synth``, ``build --agent``): one
    decoder per declared module in its declared shape, worked out here because ``hdl``
    knows no firmware. The learning registers keep their reset values (the firmware
    writes them), so ``--agent mba`` is the default coprocessor, byte for byte."""
    from firmware.config import AgentConfig, load_config
    from firmware.declaration import load_declaration
    decl = load_declaration(agent)
    cfg = load_config(config) if config is not None else AgentConfig()
    return hdl_cli.AgentCoprocessor(
        name=decl.name, modules=tuple(d.name for d in decl.modules),
        decoders=tuple(mc.shape for mc in cfg.module_configs(decl.modules, decl.name)))


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args) or 0
    except USER_ERRORS as exc:
        print(f"mba: error: {one_line(str(exc))}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("mba: interrupted", file=sys.stderr)
        return 130


def one_line(text):
    """``text`` on one line: line breaks (from a file name, say) shown as ``\\n``."""
    return text.replace("\r", "\\r").replace("\n", "\\n")


def register(subparsers):
    """Add ``scenarios``, ``world``, ``run`` and ``train`` to the ``mba`` command."""
    p = subparsers.add_parser(
        "scenarios", help="list the built-in scenarios, or generate a map",
        description="List the built-in scenarios, one per line: name and description. "
                    "With --generate: draw map SEED of a family (sim/world/generate.py), "
                    "keep it only if the reference policy drives it to the goal "
                    "(sim/maps.py), and write it as a scenario file.")
    p.add_argument("--generate", metavar="FAMILY", default=None,
                   help="rooms, corridors or clutter")
    p.add_argument("--seed", type=int, default=None, help="the map's seed (an integer >= 0)")
    p.add_argument("--out", default=None, help="the scenario file to write (.toml)")
    p.add_argument("--force", action="store_true", help=FORCE_HELP)
    p.set_defaults(func=cmd_scenarios)

    p = subparsers.add_parser(
        "world", help="draw a scenario (optionally driven by the reference policy)",
        description="Draw a scenario like the paper's Fig. 8, as PNG or SVG (by the file "
                    "name). With --drive, run the hand-coded reference policy in it first "
                    "and draw its track; print the run's metrics.")
    _scenario_option(p)
    p.add_argument("--out", required=True, metavar="FILE.png|FILE.svg",
                   help="picture to write (format from the suffix)")
    p.add_argument("--drive", action="store_true",
                   help="run the reference policy for the scenario's task and draw the track")
    p.add_argument("--seed", type=int, default=0, help="world seed for --drive (default 0)")
    _world_options(p, "the run")
    p.add_argument("--gif", default=None, metavar="FILE.gif",
                   help="with --drive: also write an animation of the run")
    p.add_argument("--metrics", default=None, metavar="FILE.json",
                   help="with --drive: also write the run's metrics as JSON")
    p.add_argument("--force", action="store_true", help=FORCE_HELP)
    p.set_defaults(func=cmd_world)

    p = subparsers.add_parser(
        "run", help="one closed-loop run of the whole agent on a decoder backend",
        description="Run the firmware's agent in a scenario with its decoders on a backend: "
                    "the golden model, the RTL in Amaranth's simulator, the coprocessor's "
                    "Verilog under cocotb on Icarus or Verilator (the world and the firmware "
                    "then run inside the simulation and reach the RTL only over the bus), "
                    "or a board on a serial port (hardware in the loop, docs/serial.md). "
                    "Writes summary.json, trace.csv and trajectory.png into --out.")
    _scenario_option(p)
    p.add_argument("--backend", default="model", metavar="NAME",
                   help="model | amaranth | icarus | verilator | serial (default model)")
    p.add_argument("--port", default=None, metavar="DEV",
                   help="serial: the board's serial port (/dev/ttyUSB0, COM3, or a pyserial "
                        "URL such as socket://HOST:PORT)")
    p.add_argument("--baud", default=None, type=int, metavar="N",
                   help=f"serial: the board's bit rate (default {DEFAULT_BAUD})")
    p.add_argument("--uart-divisor", default=None, type=int, metavar="N",
                   help="icarus/verilator: simulate the board top and run over its UART "
                        "bridge, N clock cycles a bit (8, say), as --backend serial does")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="world seed (default 0)")
    p.add_argument("--checkpoint", default=None, metavar="CKPT",
                   help="load this trained agent into the decoders first (over the bus)")
    p.add_argument("--config", default=None, metavar="FILE.toml",
                   help="agent configuration (default: the checkpoint's, else built-in)")
    _agent_option(p, "the checkpoint's, else mba")
    p.add_argument("--steps", type=int, default=None, metavar="N",
                   help="cut the run off after N steps (default: the scenario's max_steps)")
    p.add_argument("--no-learn", action="store_true", help="run the policy without learning")
    p.add_argument("--waves", action="store_true", help="write waves into --out")
    p.add_argument("--out", default="runs/run", metavar="DIR",
                   help="output directory (default runs/run)")
    add_sim_verilog_option(p)
    p.add_argument("--build-dir", default=None, metavar="DIR",
                   help="icarus/verilator: build the Verilog here (default: a temporary one)")
    p.add_argument("--force", action="store_true", help=FORCE_HELP)
    p.set_defaults(func=cmd_run)

    p = subparsers.add_parser(
        "train", help="train the agent in a scenario and write a checkpoint",
        description="Train the firmware's agent (the modules the scenario's task needs) for "
                    "N episodes of a scenario on an in-process decoder backend, with a "
                    "progress bar, and write a checkpoint: every decoder's neuron table, every "
                    "critic and actor weight, the configuration and a format version. With "
                    "--checkpoint, resume from one and go on learning.")
    _scenario_option(p)
    p.add_argument("--episodes", required=True, type=int, metavar="N", help="episodes to run")
    p.add_argument("--out", required=True, metavar="CKPT", help="checkpoint to write (.npz)")
    p.add_argument("--seed", type=int, default=None, metavar="S",
                   help="seed of the exploration noise and the worlds (default 0, or the "
                        "checkpoint's)")
    p.add_argument("--checkpoint", default=None, metavar="CKPT",
                   help="resume from this checkpoint")
    p.add_argument("--config", default=None, metavar="FILE.toml",
                   help="learning parameters (default: built in, see configs/default.toml; or "
                        "the checkpoint's)")
    _agent_option(p, "the checkpoint's, else mba")
    p.add_argument("--backend", choices=("model", "amaranth"), default="model",
                   help="decoder backend (default model; amaranth is the RTL, ~100x slower)")
    _world_options(p, "each episode")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--force", action="store_true", help=FORCE_HELP)
    p.set_defaults(func=cmd_train)

    _evaluate_parser(subparsers)
    _sweep_parser(subparsers)


def _sweep_parser(subparsers):
    p = subparsers.add_parser(
        "sweep", help="run a sweep file's grid of protocol runs on a Dask cluster",
        description="Run every run of a sweep file (docs/sweeps.md: scenarios, seeds, "
                    "policies, backends, a grid of configuration overrides) under the "
                    "evaluation protocol, each run a Dask task: on a local cluster of "
                    "--workers processes, or on the cluster of --scheduler. Writes each "
                    "run's outputs under DIR/RUN-ID/ and the tables (runs, points, "
                    "episodes) and plots in DIR. Run again with the same DIR to resume: "
                    "complete runs are skipped, failed ones tried again.")
    p.add_argument("sweep", metavar="SWEEP.toml", help="the sweep file")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="results directory (default: runs/sweeps/<sweep file's stem>)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="a running Dask scheduler (tcp://host:8786); default: start a "
                        "LocalCluster")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="LocalCluster worker processes (default: the machine's cores)")
    p.add_argument("--no-progress", action="store_true",
                   help="a line per run instead of the progress bar")
    p.add_argument("--plan", action="store_true",
                   help="read and check the sweep file, print what it would run, write nothing")
    _agent_option(p, "the sweep file's [sweep] agent, else mba")
    p.set_defaults(func=cmd_sweep)


def cmd_sweep(args):
    """``mba sweep``: :func:`sim.sweep.run_sweep`."""
    from .sweep import load_sweep, run_sweep

    if args.scheduler is not None and args.workers is not None:
        raise MbaError("--workers starts a local cluster; with --scheduler the cluster's "
                       "own workers run the sweep: give one of the two")
    sweep = load_sweep(args.sweep, agent=args.agent)
    if args.plan:
        plan = sweep.plan()
        print(f"sweep {sweep.name} ({sweep.digest}): {sweep.description}")
        for key, value in plan.items():
            print(f"{key.replace('_', ' '):20s} {value}")
        return 0
    out = args.out or str(Path("runs") / "sweeps" / Path(args.sweep).stem)
    res = run_sweep(sweep, out, scheduler=args.scheduler, workers=args.workers,
                    progress=False if args.no_progress else None)
    return 1 if res.failed else 0


def _evaluate_parser(subparsers):
    p = subparsers.add_parser(
        "evaluate", help="the evaluation protocol: train and run a policy from many starts",
        description="The evaluation protocol of docs/results.md (sim/evaluate.py): for each "
                    "training seed, train the policy on the scenario, then run each "
                    "evaluation start (jittered by up to 15 cm and 8 degrees, sensor noise "
                    "2 cm and 2%% dropout unless the scenario has [sensors]) with "
                    "exploration off, learning on and off. Writes runs.csv and summary.json "
                    "in --out and prints the table rows.")
    _scenario_option(p)
    p.add_argument("--policy", default="arm",
                   help="arm (default), untrained, grid:G (fixed grid, G regions per input) "
                        "or reference")
    p.add_argument("--episodes", required=True, type=int, metavar="N",
                   help="training episodes per seed")
    p.add_argument("--seeds", type=int, default=10, help="training seeds 0..S-1 (default 10)")
    p.add_argument("--starts", type=int, default=10, help="starts per seed (default 10)")
    p.add_argument("--config", default=None, metavar="FILE.toml",
                   help="learning parameters (default: built in)")
    _agent_option(p, "mba")
    p.add_argument("--out", required=True, metavar="DIR", help="directory for the results")
    p.add_argument("--force", action="store_true", help=FORCE_HELP)
    p.set_defaults(func=cmd_evaluate)


#: ``runs.csv`` of ``mba evaluate``: its header row.
EVAL_CSV = lines_kind("a runs table (runs.csv of mba evaluate)", lambda line: True,
                      first=lambda line: line.startswith("policy,scenario,seed,start,"))
#: ``summary.json`` of ``mba evaluate``.
EVAL_SUMMARY = json_kind("an evaluation summary (summary.json of mba evaluate)",
                         lambda d: isinstance(d, dict) and {"protocol", "learning_on",
                                                            "learning_off"} <= d.keys())


def cmd_evaluate(args):
    """``mba evaluate``: :func:`sim.evaluate.evaluate_cell` over the seeds."""
    from firmware.config import load_config
    from firmware.declaration import load_declaration
    from hdl.contract.fileio import atomic_write_text
    from .evaluate import Protocol, aggregate, evaluate_cell, policy_decoder, records_csv
    from .world.scenario import load_scenario

    sc = load_scenario(args.scenario)
    policy_decoder(args.policy)
    if args.episodes < 0:
        raise MbaError(f"--episodes {args.episodes} is out of range; allowed: >= 0")
    protocol = Protocol(seeds=args.seeds, starts=args.starts)
    config = None if args.config is None else load_config(args.config)
    agent = None if args.agent is None else load_declaration(args.agent)
    check_output_dir(args.out, {"runs.csv": EVAL_CSV, "summary.json": EVAL_SUMMARY},
                     force=args.force, option="--out")
    records = []
    for seed in range(protocol.seeds):
        recs, _ = evaluate_cell(args.policy, sc, seed, args.episodes, protocol,
                                config=config, agent=agent)
        records += recs
        print(f"seed {seed}: reached {sum(r['reached'] for r in recs if r['learning'])}/"
              f"{protocol.starts} learning on, "
              f"{sum(r['reached'] for r in recs if not r['learning'])}/{protocol.starts} off",
              file=sys.stderr)
    summary = {"scenario": sc.name, "policy": args.policy, "episodes": args.episodes,
               "protocol": {"seeds": protocol.seeds, "starts": protocol.starts,
                            "start_jitter": list(protocol.start_jitter),
                            "noise_sigma": protocol.noise_sigma,
                            "dropout": protocol.dropout, "explore": False}}
    for learn in (True, False):
        a = aggregate([r for r in records if r["learning"] == learn])
        summary["learning_on" if learn else "learning_off"] = a
        lo, hi = a["ci95"]
        print(f"{sc.name} {args.policy} learning {'on ' if learn else 'off'}: "
              f"{a['reached']}/{a['runs']} reached ({100 * lo:.0f}-{100 * hi:.0f}% at 95%), "
              f"{a['bumps']:.2f} bumps/run, {a['bump_loops']} bump loops, "
              f"{a['path_length_cm']:.0f} cm, clearance {a['min_clearance_cm']:.0f} cm")
    out = Path(args.out)
    atomic_write_text(out / "runs.csv", records_csv(records))
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=1) + "\n")
    return 0


def _scenario_option(p):
    p.add_argument("--scenario", required=True, metavar="NAME|FILE",
                   help="a built-in name (see 'mba scenarios') or a scenario .toml file")


def _world_options(p, what):
    """Overrides of the scenario's world settings, shared by world and train."""
    p.add_argument("--bump-mode", choices=("backward", "rewind", "none"), default=None,
                   help="what a bump does (default: the scenario's)")
    p.add_argument("--max-steps", type=int, default=None, metavar="N",
                   help=f"cut {what} off after N control cycles (default: the scenario's)")
    p.add_argument("--noise", type=float, default=None, metavar="CM",
                   help="range-finder noise sigma in cm (default: the scenario's)")


#: What ``mba scenarios --generate`` writes: a scenario file with its banner line.
GENERATED_BANNER = "# Generated by mba scenarios --generate"
GENERATED_SCENARIO = lines_kind("a generated scenario (mba scenarios --generate)",
                                lambda line: True,
                                first=lambda line: line.startswith(GENERATED_BANNER))


def cmd_generate(args):
    """``mba scenarios --generate FAMILY --seed S --out FILE.toml``."""
    from hdl.contract.fileio import atomic_write_text
    from .maps import FAMILIES, generate_feasible

    if args.generate not in FAMILIES:
        raise MbaError(f"--generate {args.generate!r}: unknown family; allowed: "
                       f"{', '.join(FAMILIES)}")
    if args.seed is None or args.seed < 0:
        raise MbaError(f"--seed {args.seed}: --generate needs a map seed; allowed: an "
                       "integer >= 0")
    if args.out is None or not args.out.endswith(".toml"):
        raise MbaError(f"--out {args.out!r}: --generate writes a scenario file; allowed: a "
                       "file name ending in .toml")
    check_overwrite(args.out, GENERATED_SCENARIO, force=args.force, option="--out")
    sc, attempt = generate_feasible(args.generate, args.seed)
    text = (f"{GENERATED_BANNER} {args.generate} --seed {args.seed}: draw {attempt}, checked "
            "feasible by the reference policy\n" + sc.to_toml())
    atomic_write_text(args.out, text)
    print(f"{args.out}: {sc.description}")
    return 0


def cmd_scenarios(args):
    """Print each built-in scenario: name and description (or generate a map)."""
    from .world.scenario import builtin_names, load_scenario

    if args.generate is not None or args.seed is not None or args.out is not None:
        return cmd_generate(args)
    names = builtin_names()
    width = max(len(n) for n in names)
    for name in names:
        print(f"{name:<{width}}  {load_scenario(name).description}")
    return 0


def cmd_world(args):
    """Draw a scenario, optionally after a reference-policy run."""
    from hdl.contract.fileio import atomic_write_bytes, atomic_write_text
    from .world.plot import FIGURE_FORMATS, animate_run, figure_bytes, plot_run

    out = Path(args.out)
    fmt = FIGURE_FORMATS.get(out.suffix.lower())
    if fmt is None:
        raise MbaError(f"--out '{args.out}': unsupported picture format; allowed: a file "
                       f"name ending in {' or '.join(FIGURE_FORMATS)}")
    if args.gif is not None and Path(args.gif).suffix.lower() != ".gif":
        raise MbaError(f"--gif '{args.gif}': an animation is a GIF; allowed: a file name "
                       "ending in .gif")
    if (args.gif or args.metrics) and not args.drive:
        raise MbaError("--gif and --metrics need --drive (there is no run to show otherwise)")
    if args.max_steps is not None and args.max_steps < 1:
        raise MbaError(f"--max-steps {args.max_steps} is out of range; allowed: >= 1")
    if args.noise is not None and not args.noise >= 0:
        raise MbaError(f"--noise {args.noise} is out of range; allowed: >= 0 (cm)")

    from .world.scenario import load_scenario

    scenario = load_scenario(args.scenario)
    # every output checked before anything is written (docs/inputs.md)
    check_overwrite(out, PICTURE, force=args.force, option="--out")
    if args.gif:
        check_overwrite(args.gif, GIF, force=args.force, option="--gif")
    if args.metrics:
        check_overwrite(args.metrics, METRICS_JSON, force=args.force, option="--metrics")
    if not args.drive:
        atomic_write_bytes(out, figure_bytes(plot_run(scenario), fmt))
        print(f"wrote {out}")
        return 0

    from .reference import drive
    from .world.sensors import SensorParams
    from .world.world import World

    sensors = None
    if args.noise is not None:
        sensors = SensorParams(noise_sigma=args.noise, dropout=scenario.dropout)
    world = World(scenario, seed=args.seed, bump_mode=args.bump_mode,
                  max_steps=args.max_steps, sensors=sensors)
    metrics = drive(world)
    atomic_write_bytes(out, figure_bytes(plot_run(world=world), fmt))
    print(metrics.summary())
    print(f"wrote {out}")
    if args.gif:
        gif, n = animate_run(world)
        atomic_write_bytes(args.gif, gif)
        print(f"wrote {args.gif} ({n} frames)")
    if args.metrics:
        atomic_write_text(args.metrics, json.dumps(metrics.as_dict(), indent=2) + "\n")
        print(f"wrote {args.metrics}")
    return 0


def cmd_train(args):
    """Train, print a summary, write the checkpoint."""
    from .train import train

    if args.episodes < 1:
        raise MbaError(f"--episodes {args.episodes} is out of range; allowed: >= 1")
    if args.max_steps is not None and args.max_steps < 1:
        raise MbaError(f"--max-steps {args.max_steps} is out of range; allowed: >= 1")
    if args.noise is not None and not args.noise >= 0:
        raise MbaError(f"--noise {args.noise} is out of range; allowed: >= 0 (cm)")
    if args.seed is not None and not 0 <= args.seed < 2 ** 63:
        raise MbaError(f"--seed {args.seed} is out of range; allowed: 0 <= S < 2**63")
    from firmware.checkpoint import CHECKPOINT_KIND, load_checkpoint
    from firmware.config import load_config
    from firmware.declaration import load_declaration
    from .world.scenario import load_scenario

    out = Path(args.out)
    if out.is_dir():
        raise MbaError(f"--out '{args.out}' is a directory; allowed: a checkpoint file name")
    scenario = load_scenario(args.scenario)
    checkpoint = None if args.checkpoint is None else load_checkpoint(args.checkpoint)
    config = None if args.config is None else load_config(args.config)
    agent = None if args.agent is None else load_declaration(args.agent)
    options = dict(seed=args.seed, config=config, checkpoint=checkpoint, modules=agent,
                   bump_mode=args.bump_mode, max_steps=args.max_steps, noise_sigma=args.noise)
    try:
        check_overwrite(out, CHECKPOINT_KIND, force=args.force, option="--out")
    except MbaError:
        # A bad input is reported before the refusal: set the agent up (on the model,
        # no episode, nothing written) so that a mismatched checkpoint says so.
        train(scenario, 0, backend="model", **options)
        raise
    res = train(scenario, args.episodes, backend=args.backend,
                progress=not args.quiet and sys.stderr.isatty(), out=out, **options)
    h = res.history
    last = h[-min(len(h), 20):]
    reached = sum(e["reached"] for e in last)
    mean_steps = sum(e["steps"] for e in last) / len(last)
    bumps = sum(e["bumps"] for e in last) / len(last)
    neurons = " ".join(f"{k}={v}" for k, v in res.agent.neurons_used().items() if v)
    print(f"trained {len(h)} episodes ({res.info['episodes']} in all) in {res.seconds:.1f} s, "
          f"{res.steps} steps ({res.steps / max(res.seconds, 1e-9):.0f}/s); last {len(last)}: "
          f"reached {reached}/{len(last)}, mean steps {mean_steps:.0f}, mean bumps {bumps:.2f}")
    print(f"neurons in use: {neurons}")
    print(f"wrote {out}")
    return 0



def cmd_run(args):
    from .run import run
    _check_run_inputs(args)          # a bad input is reported first, nothing written
    check_output_dir(args.out, _run_outputs(args), force=args.force, option="--out")
    if args.backend != "serial":     # a board is checked first: nothing written if it fails
        try:                         # (the waves are opened before the run writes it)
            Path(args.out).mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise MbaError(f"--out {args.out}: cannot make the directory: "
                           f"{exc.strerror}") from None
    s = run(args.scenario, args.backend, seed=args.seed, checkpoint=args.checkpoint,
            config=args.config, agent=args.agent, steps=args.steps, learn=not args.no_learn,
            waves=args.waves,
            out_dir=args.out, build_dir=args.build_dir, rewrite=args.sim_verilog,
            port=args.port, baud=args.baud, uart_divisor=args.uart_divisor)
    rows = [("scenario", s["scenario"]), ("backend", s["backend"]), ("seed", s["seed"]),
            ("reached goal", "yes" if s["reached_goal"] else "no"), ("steps", s["steps"]),
            ("bumps", s["bumps"]), ("path length", f"{s['path_length_cm']:.0f} cm"),
            ("min clearance", f"{s['min_clearance_cm']:.0f} cm"),
            ("final goal distance", f"{s['final_goal_distance_cm']:.0f} cm"),
            ("categories", " ".join(f"{k}={v}" for k, v in s["categories"].items())),
            ("decoder trace", s["decoder_trace_sha256"][:16]),
            ("speed", f"{s['steps_per_s']} steps/s ({s['wall_s']} s)")]
    if "cycles_per_step" in s:
        rows.append(("cycles per step", s["cycles_per_step"]))
    if "port" in s:
        rows.insert(2, ("port", f"{s['port']} at {s['baud']} baud"))
    if "uart_divisor" in s:
        rows.insert(2, ("UART bridge", f"{s['uart_divisor']} clock cycles a bit"))
    width = max(len(k) for k, _ in rows)
    for k, v in rows:
        print(f"{k:<{width}}  {v}")
    print(f"wrote {args.out}/summary.json, trace.csv, trajectory.png")
    return 0


def _run_outputs(args):
    """The files ``mba run`` writes into ``--out``, and their kinds."""
    outputs = {"summary.json": RUN_SUMMARY, "trace.csv": TRACE_CSV, "trajectory.png": PNG}
    if args.waves:
        if args.backend in ("icarus", "verilator"):
            outputs.update({"*.fst": WAVES, "*.vcd": WAVES})     # the simulator's names
        else:
            outputs["waves.*.vcd"] = WAVES                     # waves.K.vcd, decoder K
    return outputs


def _check_run_inputs(args):
    from firmware.checkpoint import load_checkpoint
    from firmware.config import load_config
    from .cosim.backends import RUN_BACKENDS
    from .run import check_board_options
    from .world.scenario import load_scenario
    if args.backend not in RUN_BACKENDS:
        raise MbaError(f"unknown backend {args.backend!r}: choose one of "
                       f"{', '.join(RUN_BACKENDS)}")
    check_board_options(args.backend, port=args.port, baud=args.baud, waves=args.waves,
                        uart_divisor=args.uart_divisor)
    load_scenario(args.scenario)
    if args.checkpoint is not None:
        load_checkpoint(args.checkpoint)
    if args.config is not None:
        load_config(args.config)
    if args.agent is not None:
        from firmware.declaration import load_declaration
        load_declaration(args.agent)


if __name__ == "__main__":
    sys.exit(main())
