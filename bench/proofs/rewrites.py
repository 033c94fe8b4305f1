"""Prove the simulators' ``proven`` Verilog equivalent to ``mba verilog``'s for the
designs the closed loop and ``mba decode`` simulate: the default five-decoder
coprocessor and the default decoder (yosys ``equiv_make`` / ``equiv_struct`` /
``equiv_simple`` / ``equiv_status -assert``, :func:`hdl.flow.verilog.prove_equivalent`).
CI proves smaller designs (``tests/hdl/test_equivalence.py``); these take minutes.

    python bench/proofs/rewrites.py
"""

import sys
import tempfile
import time
from pathlib import Path

from hdl.contract.errors import MbaError
from hdl.contract.params import DecoderParams
from hdl.flow.verilog import (coprocessor_verilog, decoder_verilog, prove_equivalent,
                              simulation_verilog)
from sim.loop import agent_shapes

DESIGNS = {
    "decoder (default shape)": (lambda: decoder_verilog(DecoderParams()), "arm_decoder"),
    "coprocessor (the closed loop's five decoders)":
        (lambda: coprocessor_verilog(agent_shapes()), "mba_coprocessor"),
}


def main():
    failed = 0
    with tempfile.TemporaryDirectory(prefix="mba-prove-") as tmp:
        for k, (name, (make, top)) in enumerate(DESIGNS.items()):
            text = make()
            t = time.perf_counter()
            try:
                status = prove_equivalent(text, simulation_verilog(text, "proven"), top=top,
                                          cwd=Path(tmp) / str(k))
                verdict = status.strip().splitlines()[-1].strip()
            except MbaError as exc:  # report and go on with the next design
                verdict = f"FAILED: {exc}"
                failed += 1
            print(f"{name}: {verdict} ({time.perf_counter() - t:.0f} s)", flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
