"""A decoder's request for its decode engine: a decode or a clear asked for on the bus
(or by the coprocessor's START), held until the engine takes it, and BUSY."""

from amaranth import *
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

__all__ = ["EngineRequest"]


class EngineRequest(wiring.Component):
    """The engine request logic of one decoder (:class:`~.decoder_state.DecoderState`).

    The bus's START and CLEAR are registered first (BUSY from the write's acknowledge
    on), so that the request logic starts from registers: the write's decoding stays
    off DONE's and the requests' enables. A request is registered again before it goes
    to the engine (the bus's decoding stays off the engine's control) and, when the
    engine is shared, waits there until the engine takes it (lowest decoder first).

    Parameters
    ----------
    shared : bool
        The engine serves other decoders too: it takes the request at ``grant``; a
        decoder's own engine takes it at once.

    Attributes
    ----------
    write_start, write_clear : In(1)
        A write asks for a decode (CTRL.START, or the last INPUT word with AUTOSTART)
        or a clear (CTRL.CLEAR), in the cycle of the write.
    start : In(1)
        A decode from outside (the coprocessor's START register).
    grant : In(1)
        The engine takes the request in this cycle (``shared`` only).
    ends : In(1)
        The engine's last cycle of a decode or a clear.
    req_start, req_clear : Out(1)
        The request to the engine.
    asked : Out(1)
        A decode is asked of the engine now (it waits from here: DONE falls).
    serving : Out(1)
        The engine works for this decoder (registered).
    busy : Out(1)
        STATUS.BUSY: a decode or a clear asked for and not finished.
    """

    def __init__(self, *, shared):
        if not isinstance(shared, bool):
            raise TypeError(f"shared must be True or False, not {shared!r}")
        self.shared = shared
        super().__init__({
            "write_start": In(1), "write_clear": In(1), "start": In(1), "grant": In(1),
            "ends": In(1), "req_start": Out(1), "req_clear": Out(1), "asked": Out(1),
            "serving": Out(1), "busy": Out(1),
        })

    def elaborate(self, platform):
        m = Module()
        bus_start = Signal()
        bus_clear = Signal()
        m.d.sync += [bus_start.eq(self.write_start), bus_clear.eq(self.write_clear)]
        want_start = Signal()
        m.d.comb += want_start.eq(bus_start | self.start)
        pend_start = Signal()
        pend_clear = Signal()
        engaged = Signal()         # a request waits, or the engine works for this decoder
        new_req = Signal()
        m.d.comb += new_req.eq((want_start | bus_clear) & ~engaged)
        m.d.comb += [self.req_start.eq(pend_start), self.req_clear.eq(pend_clear)]
        # a decoder of its own has the engine at once
        taken = self.grant if self.shared else pend_start | pend_clear
        with m.If(taken):
            m.d.sync += [pend_start.eq(0), pend_clear.eq(0)]
        with m.Elif(new_req):
            m.d.sync += [pend_start.eq(~bus_clear), pend_clear.eq(bus_clear)]
            # A waiting decode is a decode in progress: DONE falls now.
            m.d.comb += self.asked.eq(~bus_clear)
        # The engine works for this decoder: (sel if shared else 1) & the engine's busy,
        # kept in a register of its own from the events that change it (the engine
        # starts the cycle after it takes the request, and is idle after ``ends``), so
        # that BUSY and the write refusal start from registers here, not from the
        # selector's ``sel``, which fans out to every value this decoder hands the
        # engine. After reset the engine clears every decoder's memory.
        mine = Signal(init=1)
        with m.If(taken):
            m.d.sync += mine.eq(1)
        with m.Elif(self.ends):
            m.d.sync += mine.eq(0)
        m.d.comb += [engaged.eq(pend_start | pend_clear | mine), self.serving.eq(mine),
                     self.busy.eq(engaged | bus_start | bus_clear)]
        return m
