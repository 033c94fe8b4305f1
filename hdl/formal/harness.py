"""What the property harnesses share: held handshakes, sticky cover flags, a free
register-bus requester and a free decoder behind it."""

from amaranth import *
from amaranth.hdl import Assume
from amaranth.hdl._ast import AnySeq

from ..rtl.decoder import ADDR_WIDTH, DecoderCore

__all__ = ["held_until_ready", "ever", "collided_in_decode", "busy_after_clear", "free_requester",
           "free_decoder"]


def held_until_ready(m, valid, ready, payload, name):
    """A handshake's "VALID held with its payload until READY", as two values:
    ``waiting`` (VALID without READY in the last cycle) and ``steady`` (VALID now, and
    each of ``payload`` as it was then). Harnesses assume or assert
    ``waiting -> steady``; the registers load every cycle, so call this outside any
    ``m.If``."""
    waiting = Signal(name=f"{name}_waiting")
    m.d.sync += waiting.eq(valid & ~ready)
    steady = valid
    for k, value in enumerate(payload):
        last = Signal.like(value, name=f"{name}_last{k}")
        m.d.sync += last.eq(value)
        steady = steady & (value == last)
    return waiting, steady


def ever(m, cond, name):
    """A flag that rises in the cycle after the first one with ``cond`` and stays up
    (for the covers: "this has happened")."""
    flag = Signal(name=name)
    with m.If(cond):
        m.d.sync += flag.eq(1)
    return flag


def collided_in_decode(m, probe, busy):
    """:func:`ever` of a collision (``probe``) while ``busy`` again after the clear that
    follows reset (the collision harnesses' covers)."""
    return ever(m, ~ResetSignal() & probe & busy_after_clear(m, busy), "in_decode")


def busy_after_clear(m, busy):
    """High while ``busy`` is high again after the clear that follows reset (a decode,
    or a CTRL.CLEAR): for the covers."""
    phase = Signal(2, name="phase_after_clear")
    with m.If((phase == 0) & ~busy):
        m.d.sync += phase.eq(1)
    with m.Elif((phase == 1) & busy):
        m.d.sync += phase.eq(2)
    return (phase == 2) & busy


def free_requester(m, ack):
    """A free register-bus requester, as a dict of the values to drive a bus with
    (:data:`~.bus.RegisterBusSignature`), each request held with its address, direction,
    data and strobes until ``ack``. Also returns ``held`` (a request is waiting)."""
    req = {"valid": AnySeq(1), "write": AnySeq(1), "addr": AnySeq(ADDR_WIDTH),
           "wdata": AnySeq(32), "wstrb": AnySeq(4)}
    held, steady = held_until_ready(m, req["valid"], ack,
                         [req[n] for n in ("write", "addr", "wdata", "wstrb")], "req")
    with m.If(~ResetSignal() & held):
        m.d.comb += Assume(steady)
    return req, held


def free_decoder(m, params):
    """A :class:`~.decoder.DecoderCore` in ``m`` behind a free requester
    (:func:`free_requester`), ``start`` free; returns ``(dut, held)`` (``held``: a request
    is waiting). The caller assumes the reset."""
    m.submodules.dut = dut = DecoderCore(params)
    req, held = free_requester(m, dut.bus.ack)
    m.d.comb += [getattr(dut.bus, n).eq(v) for n, v in req.items()]
    m.d.comb += dut.start.eq(AnySeq(1))
    return dut, held
