"""A decode stream on any backend (``mba decode``, ``mba demo``).

:func:`run_decode` decodes on a fresh decoder of a backend: in this process for the
golden model and the Amaranth simulator, else through :func:`run_job`, which writes the
job as JSON, builds the Verilog for the simulator and runs this module as a cocotb
test; the test runs the same :func:`sim.cosim.stream.decode_rows` as the in-process
backends, through the driver and the AXI4-Lite bus model, and writes the result as
JSON for the CLI to pick up.
"""

import json
import os
import shutil
import tempfile
from pathlib import Path

from .stream import decode_rows

JOB_ENV = "MBA_DECODE_JOB"


def run_decode(backend, params, learning, rows, ranges, *, waves=None, build_dir=None,
               rewrite="proven"):
    """Decode ``rows`` on a fresh decoder of ``backend``: (output text, table, registers).

    ``rewrite``: the simulators' Verilog (:data:`hdl.flow.verilog.REWRITES`)."""
    if backend in ("icarus", "verilator"):
        return run_job(backend, params, learning, rows, ranges, waves=waves,
                       build_dir=build_dir, rewrite=rewrite)
    from .backends import open_bus
    bus = open_bus(backend, params, learning=learning, waves=waves)
    try:
        return decode_rows(bus, params, learning, rows, ranges)
    finally:
        close = getattr(bus, "close", None)
        if close:
            close()


def run_job(sim, params, learning, rows, ranges, *, waves=None, build_dir=None,
            rewrite="proven"):
    from hdl.contract.errors import MbaError
    from . import runner
    with tempfile.TemporaryDirectory(prefix="mba-decode-") as tmp:
        root = Path(build_dir) if build_dir else Path(tmp)
        job = Path(tmp) / "job.json"
        result = Path(tmp) / "result.json"
        job.write_text(json.dumps({"learning": learning.to_dict(), "rows": rows,
                                   "ranges": [list(r) for r in ranges],
                                   "result": str(result)}))
        built = runner.build(params, sim, build_root=root, waves=bool(waves), rewrite=rewrite)
        try:
            runner.run(built, "sim.cosim.decode_job", test_dir=Path(__file__).parent,
                       extra_env={JOB_ENV: str(job), **runner.JOB_LOG_ENV},
                       waves=bool(waves))
        except SystemExit:
            raise MbaError(f"the {sim} simulation failed; its log is above") from None
        if waves:
            found = sorted(Path(built.build_dir).glob("*.fst")) + \
                sorted(Path(built.build_dir).glob("*.vcd"))
            if found:
                shutil.copyfile(found[0], waves)
        out = json.loads(result.read_text())
    from firmware.driver import Neuron
    return out["text"], [Neuron(*n) for n in out["table"]], out["registers"]


try:
    import cocotb
except ImportError:  # pragma: no cover - cocotb is a dependency
    cocotb = None

if cocotb is not None and os.environ.get(JOB_ENV):
    @cocotb.test()
    async def decode_job(dut):
        from hdl.contract.params import LearningParams
        from .runner import params_from_env
        from .testbench import BlockingBus, DecoderTestbench, RegisterManager, run_sync
        job = json.loads(Path(os.environ[JOB_ENV]).read_text())
        params = params_from_env()
        learning = LearningParams(**job["learning"])
        tb = DecoderTestbench(dut)
        await tb.start(axi=False)
        text, table, regs = await run_sync(
            decode_rows, BlockingBus(RegisterManager(dut)), params, learning, job["rows"],
            job["ranges"])
        Path(job["result"]).write_text(json.dumps({
            "text": text, "table": [[n.valid, n.t, n.pr, list(n.c)] for n in table],
            "registers": regs}))
