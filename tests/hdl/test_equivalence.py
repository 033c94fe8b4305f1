"""The simulators' ``proven`` Verilog is the circuit ``mba verilog`` writes: yosys
proves each rewrite equivalent to the original netlist (``hdl.flow.verilog.prove_equivalent``),
for a decoder and for a coprocessor of two decoders of different shapes (lanes 1
and 2, one and two inputs: the shared-engine and the multi-lane paths).
The default five-decoder coprocessor of the closed loop is proven by
``bench/proofs/rewrites.py`` (minutes; docs/verification.md).

``structural=False`` (a refactor: two sources of one circuit, only the flip-flops pair):
it proves the rewrite too, and refuses a register file that acknowledges late. The
register file's refactor itself is proven against its revision by
``bench/proofs/refactor.py``."""

import pytest

from hdl.contract.errors import MbaError
from hdl.rtl import registers
from hdl.contract.params import DecoderParams
from hdl.flow.verilog import (coprocessor_verilog, decoder_verilog, prove_equivalent,
                              simulation_verilog)

DESIGNS = {
    "decoder-N8-n1-L1": lambda: (decoder_verilog(DecoderParams(neurons=8, dims=1)),
                                 "arm_decoder"),
    "coprocessor-N8n1-N8n2L2": lambda: (coprocessor_verilog(
        [DecoderParams(neurons=8, dims=1), DecoderParams(neurons=8, lanes=2)]),
        "mba_coprocessor"),
}


@pytest.mark.parametrize("design", [pytest.param(d, marks=pytest.mark.slow)
                                    if d.startswith("coprocessor") else d for d in DESIGNS])
def test_proven_rewrite_is_equivalent(design, tmp_path):
    text, top = DESIGNS[design]()
    gate = simulation_verilog(text, "proven")
    assert gate != text
    status = prove_equivalent(text, gate, top=top, cwd=tmp_path)
    assert "Equivalence successfully proven!" in status
    print(status.strip().splitlines()[-2:])


def test_a_wrong_rewrite_is_refused(tmp_path):
    text, top = DESIGNS["decoder-N8-n1-L1"]()
    gate = simulation_verilog(text, "proven")
    # One register of a merged process holds its value instead of loading its input.
    i = gate.index("always @(posedge clk) begin\n")
    line = gate[i:].splitlines()[1]
    lhs = line.split(" <= ")[0].strip()
    wrong = gate.replace(line, f"    {lhs} <= {lhs} ;", 1)
    assert wrong != gate
    with pytest.raises(MbaError, match="unproven"):
        prove_equivalent(text, wrong, top=top, cwd=tmp_path)


def test_a_refactor_proof_pairs_the_flip_flops_only(tmp_path):
    text, top = DESIGNS["decoder-N8-n1-L1"]()
    status = prove_equivalent(text, simulation_verilog(text, "proven"), top=top, cwd=tmp_path,
                              structural=False)
    assert "Equivalence successfully proven!" in status


def test_a_refactor_proof_refuses_a_late_acknowledge(monkeypatch, tmp_path):
    """Every request of the mutated register file takes the table load's path: its
    acknowledge two cycles late."""
    from test_mutants import mutated
    text, top = DESIGNS["decoder-N8-n1-L1"]()
    with mutated(monkeypatch, registers,
                 "m.d.sync += [stage.eq(1), err.eq(Mux(bus.write, wr_err, ~rd_ok))]",
                 "m.d.sync += [stage.eq(2), err.eq(Mux(bus.write, wr_err, ~rd_ok))]"):
        late, _ = DESIGNS["decoder-N8-n1-L1"]()
    assert late != text
    with pytest.raises(MbaError, match="unproven"):
        prove_equivalent(text, late, top=top, cwd=tmp_path, structural=False)
