"""The testbenches can fail: deliberately broken RTL (mutants) must be caught.

Each mutant patches one block of the RTL while its Verilog is generated, builds it
under Icarus, and runs the cocotb directed cases on it, which must fail.
"""

from pathlib import Path

import pytest
from amaranth import Module, Mux, Signal, signed

from hdl.contract.params import DecoderParams
from hdl import distance, pruning, threshold_update
from hdl.verilog import write_verilog
from sim.cosim import runner

HERE = Path(__file__).resolve().parent
PARAMS = DecoderParams(neurons=16, dims=2, lanes=2)


def _distance_minus_one(self, platform):
    m = Module()
    terms = []
    for i in range(self.dims):
        diff = Signal(signed(self.cw + 1), name=f"diff{i}")
        m.d.comb += diff.eq(self.s[i] - self.c[i])
        terms.append(abs(diff))
    total = sum(terms[1:], terms[0])
    m.d.comb += self.d.eq(Mux(total == 0, 0, total - 1))
    return m


def _decay_off_by_one(orig):
    def decay(m, x, floor_value, shift, name):
        return orig(m, x, floor_value + 1, shift, name)
    return decay


MUTANTS = {
    # step 4's compare d < T becomes d <= T
    "distance_off_by_one": lambda mp: mp.setattr(distance.ManhattanDistance, "elaborate",
                                                 _distance_minus_one),
    # another polynomial for rnd()
    "lfsr_wrong_taps": lambda mp: mp.setattr(pruning, "LFSR_TAPS", 0xB401),
    # eq. (2) and the Pr decay toward floor + 1
    "decay_off_by_one": lambda mp: mp.setattr(threshold_update, "decay",
                                              _decay_off_by_one(threshold_update.decay)),
}


@pytest.mark.parametrize("mutant", list(MUTANTS))
def test_mutant_is_caught(mutant, monkeypatch, tmp_path):
    MUTANTS[mutant](monkeypatch)
    built = runner.build(PARAMS, "icarus", build_root=tmp_path,
                         verilog_fn=lambda path: write_verilog(path, PARAMS))
    monkeypatch.undo()
    # cocotb's runner exits with 1 when the simulation ran and a test failed.
    with pytest.raises(SystemExit) as exc:
        runner.run(built, "tb_decoder", test_dir=HERE,
                   testcase=["test_directed_cases", "test_random_streams"],
                   extra_env={"MBA_RANDOM_STEPS": "150"})
    assert exc.value.code == 1
