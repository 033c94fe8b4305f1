"""The active list of a decode: the indices of the active set U, which the decode engine
appends and the bus reads from the ACTIVE registers (two indices a word)."""

from amaranth import *
from amaranth.lib import wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In

from ..contract.params import INDEX_NONE, DecoderParams
from ..contract.regmap import register_map
from .registers import register_members

__all__ = ["ActiveList"]


class ActiveList(wiring.Component):
    """Two single-port LUT RAMs, the even and the odd entries of the list, with one
    address each: the engine's while it works for this decoder, the bus's otherwise
    (ACTIVE is defined only once DONE; a register, ``serving``, selects).

    Parameters
    ----------
    params : DecoderParams

    Attributes
    ----------
    serving : In(1)
        The engine works for this decoder.
    append, append_idx, out_count : In
        The engine's append of ``append_idx`` at entry ``out_count``.
    count : In(index_bits + 1)
        RESULT.COUNT: entries past it read as 0xFFFF.
    active : In(RegisterSignature) (flipped)
        The register file's ACTIVE window.
    """

    def __init__(self, params):
        if not isinstance(params, DecoderParams):
            raise TypeError(f"params must be a DecoderParams, not {params!r}")
        self.params = p = params
        ib = p.index_bits
        window = register_members(register_map(p))["ACTIVE"]
        super().__init__({
            "serving": In(1), "append": In(1), "append_idx": In(ib), "out_count": In(ib + 1),
            "count": In(ib + 1), "active": In(window.signature),
        })

    def elaborate(self, platform):
        m = Module()
        p = self.params
        aw = max(1, (p.active_words - 1).bit_length())
        act_addr = Signal(aw)
        m.d.comb += act_addr.eq(self.active.index)
        addr = Signal.like(act_addr)
        m.d.comb += addr.eq(Mux(self.serving, self.out_count >> 1, act_addr))
        data = []
        for h, name in enumerate(("even", "odd")):
            m.submodules[name] = ram = Memory(shape=unsigned(p.index_bits),
                                              depth=max(2, p.active_words), init=[])
            wp, rp = ram.write_port(), ram.read_port(domain="comb")
            m.d.comb += [rp.addr.eq(addr), wp.addr.eq(addr), wp.data.eq(self.append_idx),
                         wp.en.eq(self.append & self.serving & (self.out_count[0] == h))]
            data.append(rp.data)
        kword = self.active.index
        act_lo = Mux((kword << 1) < self.count, data[0], INDEX_NONE)
        act_hi = Mux((kword << 1) + 1 < self.count, data[1], INDEX_NONE)
        m.d.comb += [self.active.LO.r_data.eq(act_lo), self.active.HI.r_data.eq(act_hi)]
        return m
