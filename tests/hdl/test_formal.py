"""Formal properties of the RTL (``hdl/properties.py``), checked by SymbiYosys with z3:
proven by k-induction, and every cover reached (so that the proof is not vacuous)."""

import pytest

from hdl.properties import AxiLiteSlaveProperties, check

DEPTH = 24      # > the acceptance bound (17 cycles), so the induction sees a whole wait


@pytest.mark.parametrize("mode", ["prove", "cover"])
def test_axi_lite_slave(mode, tmp_path):
    harness = AxiLiteSlaveProperties()
    assert harness.accept_bound < DEPTH
    summary = check(harness, mode, depth=DEPTH, workdir=tmp_path)
    print(summary)
    assert "DONE (PASS" in summary
