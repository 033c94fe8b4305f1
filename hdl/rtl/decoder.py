"""``ArmDecoder``: the ARM decoder of Fig. 4 behind an AXI4-Lite slave.

Blocks: the decoder's state (:class:`~.decoder_state.DecoderState`: parameter and
input-vector registers decoded from the one register map in
:mod:`hdl.contract.regmap`, :class:`~.memory.NeuronMemory`, the LFSR, the results) and
its decode engine (:class:`~.decode_engine.DecodeEngine`:
:class:`~.control.ControlUnit`, :class:`~.normaliser.Normaliser`,
:class:`~.neuron_unit.NeuronUnit` and the n multipliers that the normaliser and the
centre-update unit share).

:class:`DecoderCore` is the decoder behind the internal register bus; :class:`ArmDecoder`
puts an :class:`~.bus.AxiLiteSlave` in front of it. A coprocessor
(:mod:`.coprocessor`) puts one AXI4-Lite slave in front of several decoders.
"""

from amaranth import *
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from .bus import AxiLiteSignature, AxiLiteSlave
from .decode_engine import DecodeEngine
from .decoder_state import ADDR_WIDTH, DecoderState, check_params as _check, core_members
from ..contract.regmap import register_map

__all__ = ["ArmDecoder", "DecoderCore", "ADDR_WIDTH"]


class ArmDecoder(wiring.Component):
    """One ARM decoder with an AXI4-Lite register interface.

    Parameters
    ----------
    params : DecoderParams
        Shape and number formats.
    learning : LearningParams, optional
        Reset values of the learning registers.

    Attributes
    ----------
    s_axil : In(AxiLiteSignature(12))
        The register window (``docs/arm-decoder.md``, "Register map").
    irq : Out(1)
        STATUS.DONE and CTRL.IRQ_EN.
    busy : Out(1)
        STATUS.BUSY.
    """

    def __init__(self, params=None, *, learning=None):
        self.params, self.learning = _check(params, learning)
        self.regmap = register_map(self.params)
        super().__init__({
            "s_axil": In(AxiLiteSignature(ADDR_WIDTH)),
            "irq": Out(1),
            "busy": Out(1),
        })

    def elaborate(self, platform):
        m = Module()
        m.submodules.axi = axi = AxiLiteSlave(addr_width=ADDR_WIDTH)
        m.submodules.core = core = DecoderCore(self.params, learning=self.learning)
        wiring.connect(m, wiring.flipped(self.s_axil), axi.axi)
        wiring.connect(m, axi.reg, core.bus)
        m.d.comb += [self.irq.eq(core.irq), self.busy.eq(core.busy)]
        return m


class DecoderCore(wiring.Component):
    """One ARM decoder behind the internal register bus (:data:`~.bus.RegisterBusSignature`):
    a :class:`~.decoder_state.DecoderState` with a :class:`~.decode_engine.DecodeEngine`
    of its own.

    Parameters
    ----------
    params : DecoderParams
    learning : LearningParams, optional
    collision_probe : Signal(2), optional
        Formal harnesses only (:class:`~.memory.NeuronMemory`).

    Attributes
    ----------
    bus : In(RegisterBusSignature(12))
    start : In(1)
        Start a decode, as CTRL.START does (ignored while busy).
    irq : Out(1)
    busy : Out(1)
    state : DecoderState
    engine : DecodeEngine
        Its two parts (the formal harnesses watch the engine's port).
    """

    def __init__(self, params=None, *, learning=None, collision_probe=None):
        self.params, self.learning = _check(params, learning)
        self.regmap = register_map(self.params)
        self.collision_probe = collision_probe
        self.state = DecoderState(self.params, learning=self.learning,
                                  collision_probe=collision_probe)
        self.engine = DecodeEngine(self.params)
        super().__init__(core_members())

    def elaborate(self, platform):
        m = Module()
        m.submodules.state = state = self.state
        m.submodules.engine = engine = self.engine
        wiring.connect(m, wiring.flipped(self.bus), state.bus)
        wiring.connect(m, engine.port, state.engine)
        m.d.comb += [
            state.start.eq(self.start),
            engine.start.eq(state.req_start), engine.clear.eq(state.req_clear),
            self.irq.eq(state.irq), self.busy.eq(state.busy),
        ]
        return m
