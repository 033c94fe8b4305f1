"""The gate-level netlists in lockstep with the golden model: the decoder's cocotb
testbenches (``tb_decoder.py``: the directed cases, a random stream, reset during a
decode) on the netlists that ``synth_ecp5`` (the ULX3S build) and ``synth_xilinx
-family xc2v`` (the xc2v2000 estimate) make of the Verilog ``mba verilog`` writes,
under Icarus with yosys's cell models and ours of the block RAMs (``hdl.flow.netlist``),
whose collided reads are X: so a netlist that used a collision, or a synthesis that
changed what the RTL does, fails here. The default shape (N = 128), whose table is in
block RAM; ``bench/fpga/netlist_lockstep.py`` runs the default coprocessor's netlist
over 100,000 decodes."""

import hashlib

import pytest

from hdl.contract.params import DecoderParams
from hdl.flow.verilog import decoder_verilog
from sim.cosim import runner

from test_cocotb import HERE

PARAMS = DecoderParams()


#: Each family's cells the default decoder's netlist must hold: its table's block RAM
#: ports (66 bits: four 18-bit DP16KD, two 36-bit RAMB16), a flip-flop and a LUT.
CELLS = {"ecp5": ("DP16KD #(", 4, ("TRELLIS_FF", "LUT4")),
         "xc2v": ("RAMB16_S36_S36 #(", 2, ("FDRE", "LUT4", "MULT18X18"))}


@pytest.fixture(scope="module")
def netlists(tmp_path_factory):
    """family -> (Build, netlist path), each synthesised and built once."""
    built = {}

    def get(family):
        if family not in built:
            built[family] = runner.build_netlist(
                PARAMS, "icarus", decoder_verilog(PARAMS), runner.TOPLEVEL,
                tmp_path_factory.mktemp(family), family=family)
        return built[family]
    return get


@pytest.mark.parametrize("family", ["ecp5", pytest.param("xc2v", marks=pytest.mark.slow)])
def test_the_netlist_is_mapped_onto_the_familys_cells(netlists, family):
    """Virtex-II with ``-m slow`` (~36 s of synthesis): ``make test`` checks its table's
    RAMB16 mapping in ``tests/hdl/test_verilog.py``."""
    built, path = netlists(family)
    text = path.read_text()
    ram, ports, others = CELLS[family]
    assert text.count(ram) == ports
    assert all(cell in text for cell in others)
    assert "$mem" not in text and "always @" not in text   # cells only, no behaviour
    assert built.simulated_sha256 == hashlib.sha256(path.read_bytes()).hexdigest()


SLOW = pytest.mark.slow


@pytest.mark.parametrize("family,testcase", [
    pytest.param("ecp5", "test_directed_cases", marks=SLOW),      # ~7 minutes
    ("ecp5", "test_random_streams"),
    pytest.param("ecp5", "test_reset_during_a_decode", marks=SLOW),  # ~80 s
    pytest.param("xc2v", "test_directed_cases", marks=SLOW),
    pytest.param("xc2v", "test_random_streams", marks=SLOW),      # ~2 minutes
    pytest.param("xc2v", "test_reset_during_a_decode", marks=SLOW)])
def test_the_netlist_matches_the_golden_model(netlists, family, testcase):
    """ECP5: random streams of 60 steps (~90 s) in ``make test``; resets during a
    decode (~80 s) and the directed cases with ``-m slow``. Virtex-II: all three with
    ``-m slow`` (``make test`` keeps to its time; it maps the netlist)."""
    built, _ = netlists(family)
    runner.run(built, "tb_decoder", test_dir=HERE, testcase=testcase,
               extra_env={"MBA_RANDOM_STEPS": "60"})
