"""The bus's access to the neuron table: the shadow of one neuron behind the TABLE_*
registers, its load and commit through the neuron memory's ports, and the high-water
mark H (``docs/arm-decoder.md``, sections 8 and 9)."""

from amaranth import *
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from ..contract.params import DecoderParams
from ..contract.regmap import register_map
from .memory import NeuronLayout
from .registers import register_members

__all__ = ["TablePort"]

#: The register file's registers that the table port serves.
TABLE_REGISTERS = ("TABLE_INDEX", "TABLE_CTRL", "TABLE_VALID", "TABLE_T", "TABLE_PR")


class TablePort(wiring.Component):
    """The TABLE_* registers' neuron and H.

    A table load (a TABLE_INDEX write, TABLE_CTRL.NEXT) reads TABLE_INDEX's neuron on
    port B in the cycle after the request, from the register (the bus's data stays off
    the address), and the shadow takes it at the register file's ``load``. A commit
    (TABLE_CTRL.COMMIT) is stored on port A in the cycle after the request (the bus
    transaction is still running, so no decode can start in between); a registered
    enable also keeps synthesis from merging the two write ports into one, which would
    put a multiplexer back on the data.

    H rises with a created neuron (the engine's ``rows_we``) and with a valid word that
    the bus commits; nothing lowers it but CLEAR (a pruned neuron leaves a hole).

    Parameters
    ----------
    params : DecoderParams

    Attributes
    ----------
    TABLE_INDEX, TABLE_CTRL, TABLE_VALID, TABLE_T, TABLE_PR, TABLE_C0.. : In (flipped)
        The register file's ports of these registers.
    load : In(1)
        The register file's ``load``.
    load_data : In(NeuronLayout) array
        Port B's read data, per bank.
    rd_row, wr_row : Out
        Port A's address (the commit's word), port B's (the load's).
    a_wr_en : Out(1) array
        Port A's write enable, per bank.
    word : Out(NeuronLayout)
        The shadow: port A's write data.
    serving, clearing, rows_we, rows_new : In
        The engine works for this decoder; its CLEAR; its store of ``rows_new`` into H.
    high : Out(range(N/L + 1))
        H as words per bank, ceil(H/L).
    """

    def __init__(self, params):
        if not isinstance(params, DecoderParams):
            raise TypeError(f"params must be a DecoderParams, not {params!r}")
        self.params = p = params
        regs = register_members(register_map(p))
        aw = max(1, (p.depth - 1).bit_length())
        super().__init__({
            **{name: In(regs[name].signature) for name in self.registers(p)},
            "load": In(1), "load_data": In(NeuronLayout(p)).array(p.lanes),
            "rd_row": Out(aw), "wr_row": Out(aw), "a_wr_en": Out(1).array(p.lanes),
            "word": Out(NeuronLayout(p)),
            "serving": In(1), "clearing": In(1), "rows_we": In(1),
            "rows_new": In(range(p.depth + 1)), "high": Out(range(p.depth + 1)),
        })

    @staticmethod
    def registers(params):
        """The names of the registers that the table port serves."""
        return TABLE_REGISTERS + tuple(f"TABLE_C{i}" for i in range(params.dims))

    def elaborate(self, platform):
        m = Module()
        p = self.params
        lb = p.lane_bits
        shadow = Signal(NeuronLayout(p))
        self._shadow_registers(m, shadow)
        table_index = self.TABLE_INDEX.INDEX.data
        table_bank = table_index[:lb] if lb else C(0, 1)
        with m.If(self.load):
            m.d.sync += shadow.eq(Array(d.as_value() for d in self.load_data)[table_bank])
        m.d.comb += [
            self.TABLE_INDEX.INDEX.set.eq(self.TABLE_CTRL.NEXT.stb),
            self.TABLE_INDEX.INDEX.set_data.eq(Mux(table_index == p.neurons - 1, 0,
                                                   table_index + 1)),
        ]
        commit = Signal()
        commit_idx = Signal(p.index_bits)
        table_wr = self.TABLE_CTRL.COMMIT.stb
        m.d.sync += commit.eq(table_wr)
        with m.If(table_wr):
            m.d.sync += commit_idx.eq(table_index)
        commit_bank = commit_idx[:lb] if lb else C(0, 1)
        table_row = commit_idx >> lb
        m.d.comb += [self.rd_row.eq(commit_idx >> lb), self.wr_row.eq(table_index >> lb),
                     self.word.eq(shadow)]
        for l in range(p.lanes):
            m.d.comb += self.a_wr_en[l].eq(commit & (commit_bank == l))
        rows = Signal.like(self.high)
        m.d.comb += self.high.eq(rows)
        with m.If(self.clearing & self.serving):
            m.d.sync += rows.eq(0)
        with m.Elif(self.rows_we & self.serving):
            m.d.sync += rows.eq(self.rows_new)
        with m.Elif(commit & shadow.valid & (table_row >= rows)):
            m.d.sync += rows.eq(table_row + 1)
        return m

    def _shadow_registers(self, m, shadow):
        """TABLE_VALID, TABLE_T, TABLE_PR and TABLE_C{i}: the shadow's fields."""
        fields = [(self.TABLE_VALID.VALID, shadow.valid), (self.TABLE_T.VALUE, shadow.t),
                  (self.TABLE_PR.VALUE, shadow.pr)]
        fields += [(getattr(self, f"TABLE_C{i}").VALUE, shadow.c[i])
                   for i in range(self.params.dims)]
        for port, value in fields:
            m.d.comb += port.r_data.eq(value)
            with m.If(port.w_stb):
                m.d.sync += value.eq(port.w_data)
