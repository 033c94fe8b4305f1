"""The decoder's properties proven: ABC's property-directed reachability (``pdr``, through
:mod:`hdl.formal.abc`) finds an inductive invariant for each group of assertions of
:class:`~hdl.formal.DecoderProperties`, for :class:`~hdl.formal.ResetProperties` and
for :class:`~hdl.formal.BusyWriteProperties`, on the smallest table (N 2, n 1, W 4,
L 1), whose covers reach every path of a decode: a create, an update, a full memory, a
prune, two active neurons (``tests/hdl/test_formal.py``). So they hold in every
reachable state, after any number of cycles, not only to a depth.

Each group is its own proof: all at once, pdr did not finish in 30 minutes; one at a
time each takes 15 s to 11 minutes (pdr's time varies from run to run: the figures in
``docs/verification.md``). ``make test`` proves the ``busy`` group and the reset
values (on N 4); ``-m slow`` the rest."""

import pytest

from hdl.formal import BusyWriteProperties, DecoderProperties, ResetProperties, check

# The formal harnesses' shapes: the smallest table (N 2), the shape of every proof here,
# and N 4, the bounded checks' (the reset values, and the slow proofs on N 4).
from test_formal import SMALL, TINY

#: DecoderProperties' groups proven outside ``make test`` (``-m slow``): 1-11 minutes
#: each (``busy``: 17-46 s).
SLOW_GROUPS = {"cycles", "count", "list", "readback", "high", "ranges"}


def _proven(harness, tmp_path):
    summary = check(harness, "prove", depth=1, workdir=tmp_path, solver="pdr")
    print(summary)
    return "DONE (PASS" in summary and "engine_0 (abc pdr) returned pass" in summary.lower()


@pytest.mark.parametrize("group", [pytest.param(g, marks=pytest.mark.slow)
                                   if g in SLOW_GROUPS else g
                                   for g in DecoderProperties.PROPERTIES])
def test_the_decoder_properties_are_proven(group, tmp_path):
    assert _proven(DecoderProperties(TINY, properties={group}), tmp_path)


@pytest.mark.parametrize("params", [pytest.param(TINY, marks=pytest.mark.slow), SMALL],
                         ids=["n2", "n4"])
def test_a_reset_from_any_state_leaves_the_reset_values_proven(params, tmp_path):
    """On N 4 in ``make test`` (37-52 s; it holds what the depth-24 check of
    ``test_formal.py`` asks, at every depth)."""
    assert _proven(ResetProperties(params), tmp_path)


@pytest.mark.slow
def test_a_write_refused_while_busy_changes_nothing_proven(tmp_path):
    assert _proven(BusyWriteProperties(TINY), tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("harness", [
    lambda: DecoderProperties(SMALL, properties={"busy"}),
    lambda: DecoderProperties(SMALL, properties={"count"}),
    lambda: BusyWriteProperties(SMALL)], ids=["busy", "count", "busy_write"])
def test_the_main_properties_are_proven_on_n4_too(harness, tmp_path):
    """BUSY's bound, RESULT.COUNT and the active list's count and the refused write on
    the N 4 shape as well (22 s, 363 s, 256 s; the reset values: above)."""
    assert _proven(harness(), tmp_path)


def test_pdr_is_for_proofs_only():
    with pytest.raises(ValueError, match="pdr proves only"):
        check(ResetProperties(TINY), "bmc", depth=4, workdir=".", solver="pdr")


def test_abc_that_writes_no_status_is_an_error(tmp_path, monkeypatch, capsys):
    """``hdl.formal.abc`` (SymbiYosys's yosys-abc): ABC that stops before its verdict
    (here: no model to read) is exit status 1, never a proof; a bad command line, 2."""
    from hdl.formal import abc
    monkeypatch.chdir(tmp_path)
    assert abc.main(["-c", "read_aiger missing.aig; fold; strash; pdr"]) == 1
    assert "ABC failed" in capsys.readouterr().out
    assert abc.main(["read_aiger"]) == 2
