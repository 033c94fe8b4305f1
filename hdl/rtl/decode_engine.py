"""Decode engine: the part of an ARM decoder that runs a decode (Fig. 4) and holds
nothing that outlives it: the control unit, the normaliser, the neuron unit (lanes,
trackers, update units) and the n multipliers that the normaliser and eq. (1) share.

Everything a decode reads or leaves behind (registers, neuron memory, LFSR, H, results,
the ACTIVE list) belongs to a decoder's state (:class:`~.decoder_state.DecoderState`),
reached through one :class:`EngineSignature` port, so that one engine can serve one
decoder (:class:`~.decoder.DecoderCore`) or several decoders of one shape in turn
(:class:`~.engine_selector.EngineSelector`).
"""

from amaranth import *
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from ..contract.model import decode_cycles
from ..contract.params import MUL_LATENCY, RAW_BITS, SCALE_BITS, DecoderParams
from .control import ControlUnit, Phase
from .neuron_unit import NeuronUnit, shared_members
from .normaliser import Normaliser

__all__ = ["EngineSignature", "DecodeEngine", "cycle_bits"]


def cycle_bits(params):
    """Bits of the engine's cycle counter (as :class:`~.control.ControlUnit`'s)."""
    return decode_cycles(params, 1 << params.index_bits).bit_length()


class EngineSignature(wiring.Signature):
    """The engine's port to one decoder's state, from the engine's side: ``Out`` members
    are driven by the engine (strobes valid in the phase they name), ``In`` members by
    the decoder (its registers and its memory's port A read data).

    A decoder applies the strobes only while the engine serves it; its ``In`` values
    are only used while it is served.
    """

    def __init__(self, params):
        if not isinstance(params, DecoderParams):
            raise TypeError(f"params must be a DecoderParams, not {params!r}")
        self.params = p = params
        n = p.dims
        super().__init__({
            # phase strobes
            "busy": Out(1),          # not IDLE
            "clearing": Out(1),      # CLEAR: H = 0 (port B writes the zeros)
            "norm": Out(1),          # NORM: DONE and the results of the last decode clear
            "decide": Out(1),        # DECIDE: the res_* values are stored
            "writing": Out(1),       # DECIDE or UPDATE: the active list is written
            "finish": Out(1),        # last cycle of a decode: DONE, CYCLES, DECODES
            "ends": Out(1),          # last cycle of a decode or a clear: IDLE follows
            # the decode's cycle count, valid with finish (zero before)
            "cycles": Out(cycle_bits(p)),
            # the normaliser's inputs: the decoder's INPUT and NORM_* registers
            "raw": In(signed(RAW_BITS)).array(n),
            "offset": In(signed(RAW_BITS)).array(n),
            "scale": In(unsigned(SCALE_BITS)).array(n),
            # passed through between the decoder and the neuron unit
            **shared_members(p),
        })


class DecodeEngine(wiring.Component):
    """Control unit, normaliser, neuron unit and the n shared multipliers.

    Parameters
    ----------
    params : DecoderParams

    Attributes
    ----------
    port : Out(EngineSignature(params))
        To the decoder being served.
    start, clear : In(1)
        Begin a decode or a clear of the decoder being served (sampled when not busy;
        CLEAR wins). The decoder's ``In`` values must be those of the served decoder
        from the cycle after ``start``.
    control : ControlUnit
    neuron_unit : NeuronUnit
    normaliser : Normaliser
        Its parts (the formal harnesses state invariants on the control unit's).
    """

    def __init__(self, params):
        if not isinstance(params, DecoderParams):
            raise TypeError(f"params must be a DecoderParams, not {params!r}")
        self.params = params
        self.control = ControlUnit(depth=params.depth, index_bits=params.index_bits)
        self.neuron_unit = NeuronUnit(params)
        self.normaliser = Normaliser(dims=params.dims, width=params.width)
        super().__init__({
            "port": Out(EngineSignature(params)),
            "start": In(1),
            "clear": In(1),
        })

    def elaborate(self, platform):
        m = Module()
        p = self.params
        n = p.dims
        port = self.port

        m.submodules.control = ctl = self.control
        m.submodules.neuron_unit = nu = self.neuron_unit
        m.submodules.normaliser = norm = self.normaliser
        assert len(ctl.cycles) == len(port.cycles)

        phase = ctl.phase
        m.d.comb += [
            ctl.start.eq(self.start), ctl.clear.eq(self.clear),
            nu.phase.eq(phase), nu.k.eq(ctl.k), nu.scan_end.eq(ctl.scan_end),
            ctl.create.eq(nu.create), ctl.updates.eq(nu.updates), ctl.rows.eq(port.rows),
            port.busy.eq(ctl.busy),
            port.clearing.eq(phase == Phase.CLEAR),
            port.norm.eq(phase == Phase.NORM),
            port.decide.eq(phase == Phase.DECIDE),
            port.writing.eq((phase == Phase.DECIDE) | (phase == Phase.UPDATE)),
            port.finish.eq(ctl.finish),
            port.ends.eq(ctl.ends),
            # valid with finish (when the decoders store it), zero before: the count
            # changes every cycle and goes to every decoder
            port.cycles.eq(Mux(ctl.finish, ctl.cycles, 0)),
        ]
        for name, member in shared_members(p).items():
            outer, inner = getattr(port, name), getattr(nu, name)
            pairs = zip(outer, inner) if member.dimensions else [(outer, inner)]
            for x, y in pairs:
                m.d.comb += x.eq(y) if member.flow == wiring.Out else y.eq(x)
        for i in range(n):
            m.d.comb += [norm.raw[i].eq(port.raw[i]), norm.offset[i].eq(port.offset[i]),
                         norm.scale[i].eq(port.scale[i]), nu.s[i].eq(norm.s[i])]
            # The shared multipliers: the normaliser's operands in NORM, eq. (1)'s
            # otherwise; operands and product registered (MUL_LATENCY), so that a
            # multiplier block has a register on either side.
            assert MUL_LATENCY == 2
            a = Signal(signed(max(len(norm.mul_a[i]), len(nu.mul_a[i]))), name=f"mul{i}_a")
            b = Signal(signed(max(len(norm.mul_b[i]), len(nu.mul_b[i]))), name=f"mul{i}_b")
            prod = Signal(signed(len(a) + len(b)), name=f"mul{i}_p")
            with m.If(phase == Phase.NORM):
                m.d.sync += [a.eq(norm.mul_a[i]), b.eq(norm.mul_b[i])]
            with m.Else():
                m.d.sync += [a.eq(nu.mul_a[i]), b.eq(nu.mul_b[i])]
            m.d.sync += prod.eq(a * b)
            m.d.comb += [norm.product[i].eq(prod), nu.product[i].eq(prod)]
        return m
