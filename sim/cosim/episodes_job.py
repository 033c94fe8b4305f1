"""Evaluation episodes of a trained agent on the coprocessor RTL (``icarus`` or
``verilator``): what a sweep's run on an RTL backend does (``sim/evaluate.py``).

:func:`run_episodes` (in the caller's process) builds the coprocessor's Verilog for
the checkpoint's decoder shapes and runs this module as a cocotb test. There, in a
greenlet, the firmware's agent on the AXI4-Lite bus restores the checkpoint before
every episode (the decoders' tables and registers, the weights, the noise generator)
and runs it in the world the episode describes; each episode's metrics, neurons in use
and decoder trace digest go back as JSON. The caller compares the digests with the
golden model's.
"""

import json
import os
import tempfile
from pathlib import Path

JOB_ENV = "MBA_EPISODES_JOB"
TOPLEVEL = "mba_coprocessor"


def run_episodes(sim, checkpoint, episodes, *, build_root=None, rewrite="proven"):
    """Run ``episodes`` of the agent of ``checkpoint`` on the RTL under ``sim``.

    Parameters
    ----------
    sim : {"icarus", "verilator"}
    checkpoint : Checkpoint
    episodes : list of dict
        Each: ``scenario`` (a scenario as :meth:`~sim.world.scenario.Scenario.to_dict`),
        ``noise_sigma``, ``dropout``, ``start_jitter``, ``rng`` (the world's seed
        sequence), ``learn``, ``root``.
    build_root : path, optional
        Where to build (default: a temporary directory, removed after).

    Returns
    -------
    list of dict
        Per episode: ``metrics`` (:class:`~sim.world.metrics.RunMetrics` fields),
        ``neurons`` (in use at the end, all modules), ``decoder_trace_sha256``.
    """
    from firmware.checkpoint import save_checkpoint
    from hdl.contract.errors import MbaError
    from hdl.flow.verilog import write_coprocessor_verilog
    from ..loop import agent_shapes
    from . import runner
    if checkpoint.declaration is None:
        raise MbaError(f"{checkpoint.source}: trained with Python declarations; the {sim} "
                       "job loads its agent from data: allowed: an agent declared in a file")
    shapes = agent_shapes(checkpoint.config, checkpoint.declaration)
    with tempfile.TemporaryDirectory(prefix="mba-episodes-") as tmp:
        ck = Path(tmp) / "agent.npz"
        save_checkpoint(ck, checkpoint)
        job = Path(tmp) / "job.json"
        out = Path(tmp) / "episodes.json"
        job.write_text(json.dumps({"checkpoint": str(ck), "episodes": episodes,
                                   "out": str(out)}))
        root = Path(build_root) if build_root else Path(tmp) / "build"
        name = f"episodes-{os.getpid()}"
        built = runner.build(shapes[0], sim, build_root=root, toplevel=TOPLEVEL, name=name,
                             hdl_clock=True, rewrite=rewrite,
                             verilog_fn=lambda p: write_coprocessor_verilog(p, shapes,
                                                                            name=TOPLEVEL))
        try:
            runner.run(built, "sim.cosim.episodes_job", test_dir=Path(__file__).parent,
                       extra_env={JOB_ENV: str(job), **runner.JOB_LOG_ENV})
        except SystemExit:
            raise MbaError(f"the {sim} evaluation episodes failed; the log is above") from None
        if not out.exists():
            raise MbaError(f"the {sim} evaluation episodes wrote no result; the log is above")
        return json.loads(out.read_text())


try:
    import cocotb
except ImportError:  # pragma: no cover
    cocotb = None

if cocotb is not None and os.environ.get(JOB_ENV):
    @cocotb.test()
    async def episodes(dut):
        import numpy as np

        from firmware.agent import Agent
        from firmware.checkpoint import load_checkpoint, restore
        from hdl.contract.fileio import atomic_write_text
        from ..loop import DecoderDigest, run_episode
        from ..world.scenario import scenario_from_dict
        from ..world.sensors import SensorParams
        from ..world.world import World
        from .testbench import run_firmware
        job = json.loads(Path(os.environ[JOB_ENV]).read_text())

        def body(bus):
            ck = load_checkpoint(job["checkpoint"])
            agent = Agent(bus, ck.config, ck.declaration)
            results = []
            for ep in job["episodes"]:
                restore(agent, ck)
                world = World(scenario_from_dict(ep["scenario"]),
                              sensors=SensorParams(noise_sigma=ep["noise_sigma"],
                                                   dropout=ep["dropout"]),
                              start_jitter=tuple(ep["start_jitter"]))
                digest = DecoderDigest()
                res = run_episode(agent, world, root=ep["root"], learn=ep["learn"],
                                  explore=False, rng=np.random.default_rng(ep["rng"]),
                                  on_step=digest.add_step)
                results.append({"metrics": res.metrics.as_dict(),
                                "neurons": int(sum(res.neurons.values())),
                                "decoder_trace_sha256": digest.hexdigest()})
            atomic_write_text(job["out"], json.dumps(results))

        await run_firmware(dut, body)
