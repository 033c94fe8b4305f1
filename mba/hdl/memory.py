"""Memory unit (Fig. 4): the neuron table in L banks of synchronous-read memory.

Neuron j lives in bank j mod L at address j div L. Each bank is an
``amaranth.lib.memory.Memory`` with one synchronous read port and one write port, so
synthesis maps it to block RAM (RAMB16 on Virtex-II).
"""

from amaranth import *
from amaranth.lib import data, wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In, Out

from ..decoder.params import PR_BITS, DecoderParams

__all__ = ["NeuronLayout", "NeuronMemory"]


class NeuronLayout(data.StructLayout):
    """One neuron's memory word, LSB first: centre, threshold, Pr, valid."""

    def __init__(self, params):
        super().__init__({
            "c": data.ArrayLayout(unsigned(params.cw), params.dims),
            "t": unsigned(params.tw),
            "pr": unsigned(PR_BITS),
            "valid": unsigned(1),
        })


class NeuronMemory(wiring.Component):
    """The neuron table.

    Parameters
    ----------
    params : DecoderParams

    Attributes
    ----------
    rd_addr : In array, one per bank
    rd_data : Out(NeuronLayout) array
        The word at ``rd_addr`` of the previous cycle.
    wr_addr, wr_data, wr_en : In arrays, one per bank
    """

    def __init__(self, params):
        if not isinstance(params, DecoderParams):
            raise TypeError(f"params must be a DecoderParams, not {params!r}")
        self.params = params
        layout = NeuronLayout(params)
        aw = max(1, (params.depth - 1).bit_length())
        super().__init__({
            "rd_addr": In(aw).array(params.lanes),
            "rd_data": Out(layout).array(params.lanes),
            "wr_addr": In(aw).array(params.lanes),
            "wr_data": In(layout).array(params.lanes),
            "wr_en": In(1).array(params.lanes),
        })

    def elaborate(self, platform):
        m = Module()
        p = self.params
        for b in range(p.lanes):
            mem = Memory(shape=NeuronLayout(p), depth=p.depth, init=[])
            m.submodules[f"bank{b}"] = mem
            rd = mem.read_port()
            wr = mem.write_port()
            m.d.comb += [
                rd.addr.eq(self.rd_addr[b]),
                self.rd_data[b].eq(rd.data),
                wr.addr.eq(self.wr_addr[b]),
                wr.data.eq(self.wr_data[b]),
                wr.en.eq(self.wr_en[b]),
            ]
        return m
