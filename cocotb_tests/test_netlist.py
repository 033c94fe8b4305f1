"""The gate-level netlist in lockstep with the golden model: the decoder's cocotb
testbenches (``tb_decoder.py``: the directed cases, a random stream, reset during a
decode) on the netlist that ``synth_ecp5`` makes of the Verilog ``mba verilog``
writes, under Icarus with yosys's ECP5 cell models and our DP16KD model
(``hdl.flow.netlist``), whose collided reads are X: so a netlist that used a
collision, or a synthesis that changed what the RTL does, fails here. The default
shape (N = 128), whose table is in DP16KD; ``bench/fpga/netlist_lockstep.py`` runs the
default coprocessor's netlist over 100,000 decodes."""

import hashlib

import pytest

from hdl.contract.params import DecoderParams
from hdl.flow.netlist import ecp5_netlist, ecp5_simulation_library
from hdl.flow.verilog import decoder_verilog
from sim.cosim import runner

from test_cocotb import HERE

PARAMS = DecoderParams()


@pytest.fixture(scope="module")
def netlist(tmp_path_factory):
    wd = tmp_path_factory.mktemp("netlist")
    path = ecp5_netlist(decoder_verilog(PARAMS), runner.TOPLEVEL, wd)

    def write(src):
        src.write_text(path.read_text())
    built = runner.build(PARAMS, "icarus", build_root=wd / "sim_build", verilog_fn=write,
                         name="netlist", libraries=ecp5_simulation_library)
    return built, path


def test_the_netlist_is_mapped_onto_ecp5_cells(netlist):
    built, path = netlist
    text = path.read_text()
    assert text.count("DP16KD #(") == 4             # the 66-bit table: four 18-bit ports
    assert "TRELLIS_FF" in text and "LUT4" in text
    assert "$mem" not in text and "always @" not in text   # cells only, no behaviour
    assert built.simulated_sha256 == hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.parametrize("testcase", [
    pytest.param("test_directed_cases", marks=pytest.mark.slow),   # ~7 minutes
    "test_random_streams", "test_reset_during_a_decode"])
def test_the_netlist_matches_the_golden_model(netlist, testcase):
    """A random stream of 60 steps (~90 s) and resets during a decode (~70 s) in
    ``make test``; the directed cases with ``-m slow``."""
    built, _ = netlist
    runner.run(built, "tb_decoder", test_dir=HERE, testcase=testcase,
               extra_env={"MBA_RANDOM_STEPS": "60"})
