"""The register file: one decoder's register map (:func:`~hdl.contract.regmap.register_map`)
behind the internal register bus, generated from the map's declaration.

In the pattern of amaranth-soc's ``csr.Builder`` and ``csr.Bridge``: every register of the
map becomes a port of the component (:class:`RegisterSignature`), every field a port by
its action (:data:`~hdl.contract.regmap.ACTIONS`):

==========  ===================================================================
``stored``  the register file holds it: ``data`` (out); a ``volatile`` field also
            has ``set`` and ``set_data`` (in) for the hardware's writes (a bus write
            in the same cycle wins)
``strobe``  ``stb`` (out): the write's bit, in the cycle of the write
``const``   no port: the map's value
``status``  ``r_data`` (in): what a read returns
``port``    ``r_data`` (in); ``w_stb``, ``w_data`` (out): the write's strobe, and the
            field's bits of the bus's write data (valid with ``w_stb``)
==========  ===================================================================

A writable register has ``w_stb`` (out) too: a write of it is carried out this cycle.
A window (ACTIVE) is one port for all its elements: ``index`` (out), the element that
a read addresses, and its fields' ``r_data``.

The access rules (``hdl.contract.regmap``) are decided here: a request is acknowledged
one cycle after it is seen, with ``err`` for an unmapped address, a write to an ``ro``
register, a write while ``busy``, a write with partial strobes and a write that fails
a field's ``limit`` (each changes nothing). A write of a ``loads`` field (TABLE_INDEX,
TABLE_CTRL.NEXT) is acknowledged two cycles later: ``load`` is high in the cycle
before, when the hardware takes the data the write asked for (the table shadow).
``bus.rdata`` and ``bus.err`` are zero outside the acknowledge cycle, so that a
coprocessor can OR several decoders'.
"""

import contextlib

from amaranth import *
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from ..contract.regmap import WINDOW_BYTES, RegisterMap
from .bus import RegisterBusSignature

__all__ = ["RegisterFile", "RegisterSignature", "register_members", "ADDR_WIDTH"]

#: Byte-address bits of one decoder's window.
ADDR_WIDTH = (WINDOW_BYTES - 1).bit_length()


def _field_shape(field):
    width = field.storage_width if field.action == "stored" else field.width
    return signed(width) if field.signed else unsigned(width)


def _field_members(field):
    """A field's ports, from the register file's side (:data:`ACTIONS`)."""
    shape = _field_shape(field)
    if field.action == "stored":
        return {"data": Out(shape),
                **({"set": In(1), "set_data": In(shape)} if field.volatile else {})}
    return {"strobe": {"stb": Out(1)},
            "const": {},
            "status": {"r_data": In(shape)},
            "port": {"r_data": In(shape), "w_stb": Out(1), "w_data": Out(shape)},
            }[field.action]


class RegisterSignature(wiring.Signature):
    """The ports of one register (or of a window: ``index`` of ``index_width`` bits),
    from the register file's side: one member per field that has ports, and ``w_stb``
    for a writable register."""

    def __init__(self, register, *, index_width=None):
        members = {f.name: Out(wiring.Signature(_field_members(f)))
                   for f in register.fields if _field_members(f)}
        if register.access == "rw":
            members["w_stb"] = Out(1)
        if index_width is not None:
            members["index"] = Out(index_width)
        super().__init__(members)


def _layout(regmap):
    """``(fixed, window, fixed_bits, window_bit)``: the registers, the window's
    elements, and the address bits: the fixed registers are words
    ``addr[2:2 + fixed_bits]``, the window is where ``addr[window_bit]`` is set."""
    fixed = [r for r in regmap if not r.window]
    window = [r for r in regmap if r.window]
    fixed_bits = max(r.offset >> 2 for r in fixed).bit_length()
    if not window:
        return fixed, window, fixed_bits, None
    base = window[0].offset
    window_bit = base.bit_length() - 1
    if (len({r.kind for r in window}) > 1 or base != 1 << window_bit
            or base < 4 << fixed_bits or 2 * base > WINDOW_BYTES):
        raise ValueError("a register map has at most one window, the upper half of the "
                         "register window, the fixed registers below it")
    return fixed, window, fixed_bits, window_bit


def register_members(regmap):
    """The register file's ports of ``regmap``, by register name (the window: by its
    kind), for the register file and the blocks that serve its registers
    (``In(register_members(regmap)[name].signature)``)."""
    fixed, window, _, window_bit = _layout(regmap)
    members = {r.name: Out(RegisterSignature(r)) for r in fixed
               if RegisterSignature(r).members}
    if window:
        members[window[0].kind] = Out(RegisterSignature(window[0],
                                                        index_width=window_bit - 2))
    return members


class RegisterFile(wiring.Component):
    """A decoder's register file, generated from its register map.

    Parameters
    ----------
    regmap : RegisterMap
        Registers below ``WINDOW_BYTES / 2``, and at most one window (an array of
        ``window`` registers) in the upper half.
    init : dict of str to int, optional
        Reset words by register name, for its ``stored`` fields (others: the fields'
        ``init``).

    Attributes
    ----------
    bus : In(RegisterBusSignature(12))
    busy : In(1)
        Refuse every write (STATUS.BUSY).
    load : Out(1)
        The cycle in which a ``loads`` write's data is taken.
    <register name> : Out(RegisterSignature)
        One per register with ports (the window: by its kind).
    """

    def __init__(self, regmap, *, init=None):
        if not isinstance(regmap, RegisterMap):
            raise TypeError(f"regmap must be a RegisterMap, not {regmap!r}")
        init = dict(init or {})
        for name in init:
            if name not in regmap.by_name or not any(f.action == "stored"
                                                     for f in regmap[name].fields):
                raise ValueError(f"init: {name} is not a register with stored fields")
        self.regmap = regmap
        self.init = init
        self.fixed, self.window, self.fixed_bits, self.window_bit = _layout(regmap)
        super().__init__({"bus": In(RegisterBusSignature(ADDR_WIDTH)), "busy": In(1),
                          "load": Out(1), **register_members(regmap)})

    def elaborate(self, platform):
        m = Module()
        bus = self.bus
        stored = self._storage(m)
        # 0: new request, 1: acknowledge, 2: a load's read, 3: the load
        stage = Signal(2)
        rdata = Signal(32)
        err = Signal()
        m.d.comb += [bus.rdata.eq(rdata), bus.err.eq(err), bus.ack.eq(stage == 1)]
        hit, rd_ok, wr_ok = self._decode(m)
        rd_word = Signal(32)
        m.d.comb += rd_word.eq(self._read_word(stored))

        # A write is refused as a whole (unmapped, read-only, busy, partial strobes) or
        # by a field's limit. A register's write enable needs only what its own address
        # hit does not imply: BUSY and the strobes (a hit on a writable register is a
        # mapped, writable word), and its own limit check. The address map's bit select
        # and the limits' carry chains stay in ``err``, off the clock enables of
        # hundreds of flip-flops (the ECP5's critical path, docs/fpga.md section 9).
        limit_ok = self._limit_checks(m)
        may_write = Signal()       # a write to a writable register would be carried out
        m.d.comb += may_write.eq(bus.write & ~self.busy & (bus.wstrb == 0b1111))
        wr_err = Signal()          # (used for writes only)
        refused = Cat(hit(self.regmap[name]) & ~ok for name, ok in limit_ok.items())
        m.d.comb += wr_err.eq(~(wr_ok & may_write) | refused.any())

        with m.If(stage == 1):
            m.d.sync += [stage.eq(0), rdata.eq(0), err.eq(0)]
        with m.Elif(stage == 2):
            m.d.sync += stage.eq(3)
        with m.Elif(stage == 3):
            m.d.comb += self.load.eq(1)
            m.d.sync += stage.eq(1)
        with m.Elif(bus.valid):
            m.d.sync += [stage.eq(1), err.eq(Mux(bus.write, wr_err, ~rd_ok))]
            with m.If(~bus.write & rd_ok):
                m.d.sync += rdata.eq(rd_word)
            # not an Elif: a write's enables would then wait for the read's address check
            with m.If(may_write):
                for r in self.fixed:
                    if r.access == "rw":
                        with m.If(hit(r)):
                            self._write(m, r, stored, limit_ok.get(r.name), stage)
        return m

    def _storage(self, m):
        """The stored fields' registers, by (register, field) name; a volatile field
        takes the hardware's ``set_data`` (the bus's writes come later and win). Also
        the port fields' ``w_data``."""
        stored = {}
        for r in self.fixed:
            for f in r.fields:
                if f.action != "stored":
                    continue
                init = f.get(self.init[r.name]) if r.name in self.init else f.init
                reg = Signal(_field_shape(f), init=init, name=f"{r.name}_{f.name}".lower())
                port = getattr(getattr(self, r.name), f.name)
                m.d.comb += port.data.eq(reg)
                if f.volatile:
                    with m.If(port.set):
                        m.d.sync += reg.eq(port.set_data)
                stored[r.name, f.name] = reg
            for f in r.fields:
                if f.action == "port":     # the data always, valid with w_stb
                    port = getattr(getattr(self, r.name), f.name)
                    m.d.comb += port.w_data.eq(self.bus.wdata[f.lsb:f.lsb + f.width])
        return stored

    def _decode(self, m):
        """Address decoding: ``(hit(register), rd_ok, wr_ok)``. The fixed registers are
        words ``addr[2:2 + fixed_bits]`` of the lowest ``4 << fixed_bits`` bytes; the
        window is the upper half."""
        addr = self.bus.addr
        fb = self.fixed_bits
        widx = addr[2:2 + fb]
        low_ok = Signal()          # word aligned and below the fixed registers' end
        m.d.comb += low_ok.eq((addr[:2] == 0) & (addr[2 + fb:] == 0))
        mapped = sum(1 << (r.offset >> 2) for r in self.fixed)
        writable = sum(1 << (r.offset >> 2) for r in self.fixed if r.access != "ro")
        in_window = Signal()
        if self.window:
            first = self.window[0].offset >> 2
            m.d.comb += in_window.eq((addr[:2] == 0) & (addr[2:] >= first)
                                     & (addr[2:] < first + len(self.window)))
            m.d.comb += getattr(self, self.window[0].kind).index.eq(addr[2:self.window_bit])
        rd_ok = Signal()
        wr_ok = Signal()
        m.d.comb += [
            rd_ok.eq((low_ok & C(mapped, 1 << fb).bit_select(widx, 1)) | in_window),
            wr_ok.eq(low_ok & C(writable, 1 << fb).bit_select(widx, 1)),
        ]

        def hit(r):
            """This request addresses register ``r`` (given ``low_ok``)."""
            return low_ok & (widx == (r.offset >> 2))
        return hit, rd_ok, wr_ok

    def _read_word(self, stored):
        """The read data: a mux tree over the fixed registers' word index in which
        unmapped words are don't-cares (an unmapped read returns 0 through the error
        path), and the window's element in the upper half."""
        addr = self.bus.addr
        fixed_word = _mux_tree({r.offset >> 2: self._read_value(r, stored)
                                for r in self.fixed}, addr[2:2 + self.fixed_bits])
        if not self.window:
            return fixed_word
        r = self.window[0]
        return Mux(addr[self.window_bit], self._read_value(r, stored, getattr(self, r.kind)),
                   fixed_word)

    def _read_value(self, r, stored, ports=None):
        """The word a read of register ``r`` returns (strobes read as 0)."""
        ports = ports if ports is not None else getattr(self, r.name, None)
        values = {}
        for f in r.fields:
            if f.action == "stored":
                values[f.name] = stored[r.name, f.name]
            elif f.action == "const":
                values[f.name] = C(f.value, f.width)
            elif f.action in ("status", "port"):
                values[f.name] = getattr(ports, f.name).r_data
        return _pack(r, **values)

    def _limit_checks(self, m):
        """By register name, for each register with limited fields: the write data
        passes every limit."""
        checks = {}
        word = self.bus.wdata
        for r in self.fixed:
            limited = [f for f in r.fields if f.limit is not None]
            if limited:
                ok = Signal(name=f"{r.name.lower()}_ok")
                m.d.comb += ok.eq(Cat(word[f.lsb:f.lsb + f.width] < f.limit
                                      for f in limited).all())
                checks[r.name] = ok
        return checks

    def _write(self, m, r, stored, ok, stage):
        """What a write of ``bus.wdata`` to register ``r`` does (its enables given;
        ``ok``: its limit check, or None)."""
        word = self.bus.wdata
        ports = getattr(self, r.name)
        with m.If(ok) if ok is not None else contextlib.nullcontext():
            m.d.comb += ports.w_stb.eq(1)
            for f in r.fields:
                bits = word[f.lsb:f.lsb + f.width]
                port = getattr(ports, f.name)
                if f.action == "stored":
                    m.d.sync += stored[r.name, f.name].eq(bits)
                    if f.loads:
                        m.d.sync += stage.eq(2)
                elif f.action == "strobe":
                    m.d.comb += port.stb.eq(bits)
                    if f.loads:
                        with m.If(bits):
                            m.d.sync += stage.eq(2)
                else:
                    m.d.comb += port.w_stb.eq(1)


def _mux_tree(entries, sel):
    """A mux tree selecting ``entries[sel]`` (``entries``: index -> value); an index
    with no entry is a don't-care, so a subtree without entries costs nothing."""
    def build(lo, bits):
        here = {k: v for k, v in entries.items() if lo <= k < lo + (1 << bits)}
        if not here:
            return None
        if bits == 0:
            return here[lo]
        half = 1 << (bits - 1)
        a = build(lo, bits - 1)
        b = build(lo + half, bits - 1)
        if a is None or b is None:
            return b if a is None else a
        return Mux(sel[bits - 1], b, a)
    return build(0, len(sel))


def _pack(reg, **values):
    """Cat the given field values into a register word by the map's field offsets."""
    parts = []
    pos = 0
    for f in sorted(reg.fields, key=lambda f: f.lsb):
        if f.name not in values:
            continue
        if f.lsb > pos:
            parts.append(C(0, f.lsb - pos))
        v = values[f.name]
        v = v.as_unsigned() if hasattr(v, "as_unsigned") else v
        parts.append(v[:f.width] if len(v) >= f.width else v)
        if len(v) < f.width:
            parts.append(C(0, f.width - len(v)))
        pos = f.lsb + f.width
    return Cat(*parts) if parts else C(0, 32)
