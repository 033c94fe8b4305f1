"""Engine selector: one :class:`~.decode_engine.DecodeEngine` for several decoders of one
shape (:class:`~.decoder_state.DecoderState` with ``shared=True``).

Serialisation rule: when the engine is idle, it takes the request (decode or clear) of
the lowest-numbered decoder that asks (``req_start``/``req_clear``), in the cycle of
the request if it is free then; the others wait, BUSY. ``sel`` (one-hot, registered
at the grant) names the decoder being served; after reset it is all ones, so the clear
that follows reset zeroes every decoder's memory at once, as a stand-alone decoder's
does.

The engine's outputs go to every decoder (each applies them only while its ``sel``
bit is set); its inputs are the OR of the decoders' values, which are zero unless
selected, so there is no multiplexer on them.
"""

from functools import reduce

from amaranth import *
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from ..contract.params import DecoderParams
from .decode_engine import EngineSignature

__all__ = ["EngineSelector"]


def _at(obj, path):
    for e in path:
        obj = obj[e] if isinstance(e, int) else getattr(obj, e)
    return obj


def _indices(dims):
    """Every index tuple of an array member of these dimensions (``()`` for none)."""
    if not dims:
        return [()]
    return [(i,) + rest for i in range(dims[0]) for rest in _indices(dims[1:])]


class EngineSelector(wiring.Component):
    """Connects one engine to ``count`` decoders of shape ``params``.

    Attributes
    ----------
    engine : In(EngineSignature(params))
        To the engine's ``port``.
    start, clear : Out(1)
        To the engine's ``start`` and ``clear``.
    decoders : Out(EngineSignature(params)) array
        To each decoder's ``engine`` port.
    req_start, req_clear : In(count)
        Decoder k's requests in bit k.
    grant : Out(count)
        The decoder whose request the engine takes this cycle (one-hot or 0).
    sel : Out(count)
        The decoder being served (registered).
    """

    def __init__(self, params, *, count):
        if not isinstance(params, DecoderParams):
            raise TypeError(f"params must be a DecoderParams, not {params!r}")
        if not isinstance(count, int) or count < 1:
            raise TypeError(f"count must be a positive integer, not {count!r}")
        self.params = params
        self.count = count
        sig = EngineSignature(params)
        super().__init__({
            "engine": In(sig),
            "start": Out(1),
            "clear": Out(1),
            "decoders": Out(sig).array(count),
            "req_start": In(count),
            "req_clear": In(count),
            "grant": Out(count),
            "sel": Out(count, init=(1 << count) - 1),
        })

    def elaborate(self, platform):
        m = Module()
        K = self.count
        eng = self.engine

        for path, member in EngineSignature(self.params).members.flatten():
            if not member.is_port:
                continue
            for idx in _indices(member.dimensions):
                ev = _at(eng, path + idx)
                dv = [_at(self.decoders[k], path + idx) for k in range(K)]
                if member.flow == Out:      # driven by the engine: to every decoder
                    m.d.comb += [d.eq(ev) for d in dv]
                else:                       # driven by the decoders: zero unless selected
                    m.d.comb += ev.eq(reduce(lambda a, b: a | b, (Value.cast(d) for d in dv)))

        # Lowest decoder first, when the engine is idle.
        req = Signal(K)
        first = Signal(K)
        take = Signal()             # some request is taken this cycle
        m.d.comb += req.eq(self.req_start | self.req_clear)
        for k in reversed(range(K)):
            with m.If(req[k]):
                m.d.comb += first.eq(1 << k)
        m.d.comb += [
            self.grant.eq(Mux(eng.busy, 0, first)),
            take.eq(~eng.busy & req.any()),
            self.start.eq((self.grant & self.req_start).any()),
            self.clear.eq((self.grant & self.req_clear).any()),
        ]
        with m.If(take):
            m.d.sync += self.sel.eq(self.grant)
        return m
