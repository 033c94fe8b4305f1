"""Run the cocotb testbenches (``tb_decoder.py``) on the Verilog that ``mba verilog``
writes, byte for byte (no simulator rewrite; a test checks the digest), for several
decoder shapes, each with its own build directory, under Icarus (default) and
Verilator.

``SIM=icarus`` (default), ``SIM=verilator`` or ``SIM=all`` picks the simulators;
``WAVES=1`` writes waves into each build directory. ``make test`` runs Verilator on one
shape (``CI_VERILATOR_SHAPE``); ``-m slow`` runs it on the others.
"""

import hashlib
import os
from pathlib import Path

import pytest

from hdl.contract.params import DecoderParams
from sim.cosim import runner
from hdl.flow.tools import verilator_env
from sim.cli import main

HERE = Path(__file__).resolve().parent
SHAPES = {
    "N16-n2-W8-L1": DecoderParams(neurons=16, dims=2, width=8, lanes=1),
    "N32-n3-W6-L4": DecoderParams(neurons=32, dims=3, width=6, lanes=4, centre_frac=4),
    "N128-n2-W8-L1": DecoderParams(),
    "N64-n1-W12-L8": DecoderParams(neurons=64, dims=1, width=12, lanes=8, centre_frac=0),
}


#: The shape each simulator runs in ``make test``: Icarus runs every shape; Verilator
#: (a build of a minute or more each) runs this one, the others with ``-m slow``.
CI_VERILATOR_SHAPE = "N16-n2-W8-L1"


def builds():
    """(shape, simulator) pairs: the builds, one a module-scoped fixture value each."""
    want = os.environ.get("SIM", "icarus")
    sims = list(runner.SIMULATORS) if want == "all" else [want]
    out = []
    for sim in sims:
        for shape in SHAPES:
            marks = []
            if sim == "verilator" and verilator_env() is None:
                marks.append(pytest.mark.skip(reason="the verilator wheel is not installed"))
            if sim == "verilator" and shape != CI_VERILATOR_SHAPE:
                marks.append(pytest.mark.slow)
            out.append(pytest.param((shape, sim), id=f"{shape}-{sim}", marks=marks))
    return out


@pytest.fixture(scope="module", params=builds())
def built(request, tmp_path_factory):
    shape, sim = request.param
    params = SHAPES[shape]
    waves = os.environ.get("WAVES") == "1"
    return runner.build(params, sim, build_root=tmp_path_factory.mktemp("sim_build"),
                        waves=waves)


def test_the_simulated_file_is_what_mba_verilog_writes(built, tmp_path):
    p = built.params
    out = tmp_path / "arm_decoder.v"
    assert main(["verilog", "--neurons", str(p.neurons), "--dims", str(p.dims), "--width",
                 str(p.width), "--lanes", str(p.lanes), "--centre-frac", str(p.centre_frac),
                 "-o", str(out)]) == 0
    written = hashlib.sha256(out.read_bytes()).hexdigest()
    assert built.rewrite == "exact"
    assert built.simulated_sha256 == built.generated_sha256 == written


#: The bus's own cases (the AXI handshakes, unmapped and read-only addresses, irq): the
#: same logic at every N, so the default shape (N 128, the slowest to simulate) runs
#: them with ``-m slow`` only (``conftest.py`` marks them); ``make test`` runs them on
#: the three other shapes.
BUS_CASES = ("test_idle_and_backpressure", "test_unmapped_and_readonly_accesses",
             "test_irq_follows_done")
SLOW_BUS_SHAPE = "N128-n2-W8-L1"


@pytest.mark.parametrize("testcase", [
    "test_directed_cases", "test_random_streams", "test_idle_and_backpressure",
    "test_unmapped_and_readonly_accesses", "test_reset_during_a_decode",
    "test_irq_follows_done"])
def test_decoder(built, testcase):
    steps = "200" if built.params.neurons <= 64 else "120"
    runner.run(built, "tb_decoder", test_dir=HERE,
               testcase=testcase, extra_env={"MBA_RANDOM_STEPS": steps},
               waves=os.environ.get("WAVES") == "1")
