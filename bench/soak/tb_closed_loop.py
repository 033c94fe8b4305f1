"""cocotb module for bench/soak/closed_loop.py: the Verilator part of the closed-loop soak.

Runs inside the simulator's process on the coprocessor's Verilog (five ARM decoders,
the clock in the HDL wrapper). One agent on the coprocessor's bus
(:class:`~sim.cosim.testbench.RegisterManager` and
:class:`~sim.cosim.testbench.BlockingBus`, as ``mba run --backend verilator``), its
exploration seeded as the model side's, runs the job's episodes one after another with
the soak's own :class:`closed_loop.Soak` (the same worlds, seeds, checks and
digests as the model side in the main process), compares each episode with the
expected record and stops at the first mismatch. It samples the resident memory of
this process (the simulator's), and writes its summary to the job's ``out`` file,
also when the firmware raises.
"""

import json
import os
import traceback
from pathlib import Path

import cocotb
from cocotb.utils import get_sim_time
from closed_loop import JOB_ENV, Soak, state_digest


@cocotb.test()
async def soak_closed_loop(dut):
    from firmware.agent import Agent
    from firmware.config import AgentConfig
    from sim.cosim.testbench import (
        CLOCK_NS,
        BlockingBus,
        DecoderTestbench,
        RegisterManager,
        run_sync,
    )
    job = json.loads(Path(os.environ[JOB_ENV]).read_text())
    out = Path(job["out"])
    tb = DecoderTestbench(dut)
    await tb.start(axi=False)
    manager = RegisterManager(dut)
    expected = job["expected"]

    def body():
        bus = BlockingBus(manager)
        agent = Agent(bus, AgentConfig().with_seed(job["seed"]))
        soak = Soak(agent, job["seed"], label="verilator", scenarios=job["scenarios"],
                    v_bound=job["v_bound"], w_bound=job["w_bound"], rss_every=job["rss_every"],
                    progress_every=job["progress_every"],
                    cycle_counter=lambda: get_sim_time("ns") / CLOCK_NS,
                    bus_counter=lambda: bus.accesses)
        error = None
        try:
            soak.run(episodes=len(expected), expected=expected, stop_on_mismatch=True)
        except Exception:  # noqa: BLE001 (reported in the summary; the test then fails)
            error = traceback.format_exc()
        s = soak.summary()
        s["error"] = error
        if error is None and soak.mismatches == 0 and soak.episodes == len(expected):
            s["final_state_sha256"] = state_digest(agent)
            s["final_state_equal"] = s["final_state_sha256"] == job["expected_state_sha256"]
            if not s["final_state_equal"]:
                s["mismatches"] += 1
                s["first_mismatch"] = {"episode": soak.episodes - 1, "fields": ["final_state"],
                                       "expected": job["expected_state_sha256"],
                                       "got": s["final_state_sha256"]}
        else:
            s["final_state_equal"] = None
        return s

    s = await run_sync(body)
    out.write_text(json.dumps(s, indent=1) + "\n")
    assert s["error"] is None, s["error"]
    assert s["mismatches"] == 0, f"mismatch: {s['first_mismatch']}"
