"""Register-level driver of one ARM decoder: what the MicroBlaze firmware called.

The driver knows the hardware only through the register map
(:mod:`hdl.contract.regmap`) and a *bus*: any object with

- ``read(addr) -> (data, resp)`` and ``write(addr, data) -> resp`` (AXI4-Lite
  semantics, resp 0 = OKAY, 2 = SLVERR),
- ``wait_idle()``: return once STATUS.BUSY is clear (the hardware backends wait for
  an edge; the golden model is never busy),
- optionally ``batch(ops)``: perform a list of operations in order and return their
  results, as :func:`run_ops` does one by one; a simulator backend does the whole
  list in one visit to the simulator. An operation is ``("r", addr)`` (result
  ``(data, resp)``), ``("w", addr, data)`` (result ``resp``) or ``("wait",)``
  (result None).

The golden model (:class:`hdl.contract.model.ArmDecoderModel`), the Amaranth simulator
(:class:`sim.cosim.amaranth_backend.AmaranthBus`) and the cocotb backends are such buses, so
the firmware runs unchanged on each.
"""

import dataclasses

from hdl.contract.regmap import DecodeResult
from hdl.contract.params import INDEX_NONE, DecoderParams, normaliser_scale
from hdl.contract.regmap import ID_VALUE, register_map
from hdl.contract.errors import MbaError

__all__ = ["ArmDecoderDriver", "BusError", "Neuron", "bus_operation", "run_ops"]


def bus_operation(bus, op):
    """Call ``bus`` for one operation of a batch and return what the call returns.

    ``op`` is ``("r", addr)`` (a read: ``(data, resp)``), ``("w", addr, data)`` or
    ``("w", addr, data, strb)`` (a write: ``resp``), or ``("wait",)`` (wait until
    idle: None). On a coroutine manager (``sim.cosim.testbench``) the call returns
    a coroutine, which the caller awaits.
    """
    kind = op[0]
    if kind == "r":
        return bus.read(op[1])
    if kind == "w":
        return bus.write(*op[1:])
    if kind == "wait":
        return bus.wait_idle()
    raise ValueError(f"unknown bus operation {op!r}")


def run_ops(bus, ops):
    """Perform ``ops`` on ``bus``: with its ``batch`` when it has one, else one by one."""
    batch = getattr(bus, "batch", None)
    if batch is not None:
        return batch(ops)
    return [bus_operation(bus, op) for op in ops]


class BusError(RuntimeError):
    """A register access got SLVERR: a driver bug or a busy decoder."""


class Neuron(tuple):
    """One neuron of a saved table: ``(valid, t, pr, (c_0, ..., c_n-1))``."""

    __slots__ = ()

    def __new__(cls, valid, t, pr, c):
        return super().__new__(cls, (bool(valid), int(t), int(pr), tuple(int(x) for x in c)))

    valid = property(lambda self: self[0])
    t = property(lambda self: self[1])
    pr = property(lambda self: self[2])
    c = property(lambda self: self[3])


class ArmDecoderDriver:
    """Drive one ARM decoder over a register bus.

    Parameters
    ----------
    bus
        The backend (see the module docstring).
    params : DecoderParams
        The shape the firmware expects; checked against the CONFIG registers.
    base : int
        Byte address of the decoder's window on the bus (a coprocessor holds several).
    """

    def __init__(self, bus, params=None, *, base=0):
        self.bus = bus
        self.base = base
        self.params = params or DecoderParams()
        self.map = register_map(self.params)
        self._a = {r.name: base + r.offset for r in self.map}
        names = ("ID", "CONFIG0", "CONFIG1")
        got = run_ops(bus, [("r", self._a[name]) for name in names])   # one visit
        (ident, id_resp), (word0, _), (word1, _) = got
        if not id_resp and ident != ID_VALUE:
            raise MbaError(f"no ARM decoder at 0x{base:X}: ID reads 0x{ident:08X}, expected "
                           f"0x{ID_VALUE:08X}")
        for name, (_, resp) in zip(names, got):
            if resp:
                raise BusError(f"read of {name} got SLVERR")
        cfg0 = self.map["CONFIG0"].unpack(word0)
        cfg1 = self.map["CONFIG1"].unpack(word1)
        p = self.params
        want = {"NEURONS": p.neurons, "DIMS": p.dims, "LANES": p.lanes,
                "WIDTH": p.width, "CENTRE_FRAC": p.centre_frac}
        got = {**cfg0, **cfg1}
        bad = [f"{k.lower()} {got[k]} (expected {v})" for k, v in want.items() if got[k] != v]
        if bad:
            raise MbaError(f"decoder at 0x{base:X} has another shape: " + ", ".join(bad))
        self._ctrl = 0
        # What every decode uses, looked up once.
        m = self.map
        # (shift, mask) of the unsigned fields read after every decode
        self._f_full, self._f_used, self._f_created, self._f_pruned = (
            (f.lsb, (1 << f.width) - 1) for f in (
                m["STATUS"].field("FULL"), m["STATUS"].field("USED"),
                m["EVENTS"].field("CREATED"), m["EVENTS"].field("PRUNED")))
        self._input_addrs = [self._a[f"INPUT{k}"] for k in range(p.input_words)]
        self._decode_tail = [("wait",), ("r", self._a["STATUS"]), ("r", self._a["EVENTS"]),
                             ("r", self._a["ACTIVE0"])]
        self._autostart_mask = m["CTRL"].field("AUTOSTART").mask
        self._start = m["CTRL"].pack(START=1)

    # ------------------------------------------------------------- raw access
    def read(self, name):
        data, resp = self.bus.read(self._a[name])
        if resp:
            raise BusError(f"read of {name} got SLVERR")
        return data

    def write(self, name, value):
        resp = self.bus.write(self._a[name], value & 0xFFFFFFFF)
        if resp:
            raise BusError(f"write of {name} got SLVERR")

    def field(self, reg, name):
        return self.map[reg].field(name).get(self.read(reg))

    # ------------------------------------------------------------- set-up
    def configure(self, learning=None, *, ranges=None, autostart=True, irq=True):
        """Load the learning registers and the normaliser, and set CTRL.

        Parameters
        ----------
        learning : LearningParams, optional
        ranges : sequence of (low, high), optional
            Raw input range per dimension; ``high`` maps onto the top code.
        autostart : bool
            A write of the last INPUT word starts a decode (one bus write fewer).
        irq : bool
            Drive the irq output from STATUS.DONE.
        """
        self.bus.wait_idle()
        if learning is not None:
            regs = learning.registers(self.params)
            for name in ("T_INI", "T_MIN", "PR_MIN", "PRUNE_AT", "LFSR"):
                self.write(name, regs[name])
            self.write("RATES", self.map["RATES"].pack(
                ALPHA_SHIFT=regs["ALPHA_SHIFT"], GAMMA_SHIFT=regs["GAMMA_SHIFT"],
                ETA_SHIFT=regs["ETA_SHIFT"]))
        if ranges is not None:
            self.set_ranges(ranges)
        self._ctrl = self.map["CTRL"].pack(AUTOSTART=int(autostart), IRQ_EN=int(irq))
        self.write("CTRL", self._ctrl)

    def set_ranges(self, ranges):
        """Set each dimension's normaliser from a raw range ``(low, high)``."""
        p = self.params
        if len(ranges) != p.dims:
            raise MbaError(f"need {p.dims} input ranges, got {len(ranges)}")
        for i, (low, high) in enumerate(ranges):
            self.write(f"NORM_OFFSET{i}", low & 0xFFFF)
            self.write(f"NORM_SCALE{i}", normaliser_scale(low, high, p.width))

    def clear(self):
        """Mark every neuron unused (CTRL.CLEAR) and wait for it."""
        self.write("CTRL", self._ctrl | self.map["CTRL"].pack(CLEAR=1))
        self.bus.wait_idle()

    # ------------------------------------------------------------- decode
    def decode(self, raw):
        """Decode one raw input vector; return a :class:`DecodeResult`.

        ``active`` is returned sorted ascending (the register order is bank-major).
        """
        n = self.params.dims
        if len(raw) != n:
            raise MbaError(f"a decode needs {n} raw inputs, got {len(raw)}")
        if min(raw) < -0x8000 or max(raw) > 0x7FFF:
            bad = next(x for x in raw if not -0x8000 <= x <= 0x7FFF)
            raise MbaError(f"raw input {bad} does not fit 16 signed bits")
        ops = [("w", addr, (raw[2 * k] & 0xFFFF)
                | ((raw[2 * k + 1] & 0xFFFF) << 16 if 2 * k + 1 < n else 0))
               for k, addr in enumerate(self._input_addrs)]
        if not self._ctrl & self._autostart_mask:
            ops.append(("w", self._a["CTRL"], self._ctrl | self._start))
        # One visit to the bus: the inputs, the wait, and what a decode mostly reports
        # (ACTIVE past COUNT reads 0xFFFF, so RESULT need not be read first).
        ops += self._decode_tail
        res = run_ops(self.bus, ops)
        n_w = len(ops) - 4
        if any(res[:n_w]):
            raise BusError("a write of INPUT or CTRL got SLVERR")
        for (_, resp), name in zip(res[-3:], ("STATUS", "EVENTS", "ACTIVE0")):
            if resp:
                raise BusError(f"read of {name} got SLVERR")
        return self._outcome(res[-3][0], res[-2][0], res[-1][0])

    def result(self, *, cycles=False):
        """Read the outcome of the last decode."""
        out = self._outcome(self.read("STATUS"), self.read("EVENTS"), self.read("ACTIVE0"))
        if cycles:
            out = dataclasses.replace(out, cycles=self.read("CYCLES"))
        return out

    def _outcome(self, status, events, active0):
        """A :class:`DecodeResult` from STATUS, EVENTS and ACTIVE0 (and ACTIVE1.. as needed)."""
        lo, hi = active0 & 0xFFFF, active0 >> 16
        if lo == INDEX_NONE:
            active = ()
        elif hi == INDEX_NONE:
            active = (lo,)
        else:
            active = [lo, hi]
            for k in range(1, self.params.active_words):
                w = self.read(f"ACTIVE{k}")
                lo, hi = w & 0xFFFF, w >> 16
                if lo == INDEX_NONE:
                    break
                active.append(lo)
                if hi == INDEX_NONE:
                    break
                active.append(hi)
            active = tuple(sorted(active))
        (sc, mc), (sp, mp) = self._f_created, self._f_pruned
        (sf, mf), (su, mu) = self._f_full, self._f_used
        created, pruned = (events >> sc) & mc, (events >> sp) & mp
        return DecodeResult(active, None if created == INDEX_NONE else created,
                            None if pruned == INDEX_NONE else pruned,
                            bool((status >> sf) & mf), (status >> su) & mu, 0)

    # ------------------------------------------------------------- the neuron table
    def read_table(self):
        """Every neuron, as a list of :class:`Neuron` (index order), in one batch."""
        p = self.params
        words = [f"TABLE_C{i}" for i in range(p.dims)] + ["TABLE_VALID", "TABLE_T",
                                                           "TABLE_PR"]
        nxt = ("w", self._a["TABLE_CTRL"], self.map["TABLE_CTRL"].pack(NEXT=1))
        ops = [("wait",), ("w", self._a["TABLE_INDEX"], 0)]
        for j in range(p.neurons):
            ops += [("r", self._a[w]) for w in words] + ([nxt] if j + 1 < p.neurons else [])
        res = run_ops(self.bus, ops)
        names = ["wait", "TABLE_INDEX"] + (words + ["TABLE_CTRL"]) * p.neurons
        for (op, got, name) in zip(ops, res, names):
            if (got[1] if op[0] == "r" else got):
                raise BusError(f"{'read' if op[0] == 'r' else 'write'} of {name} got SLVERR")
        vals = [got[0] for op, got in zip(ops, res) if op[0] == "r"]
        n = len(words)
        return [Neuron(v[p.dims], v[p.dims + 1], v[p.dims + 2], v[:p.dims])
                for v in (vals[j * n:(j + 1) * n] for j in range(p.neurons))]

    def write_table(self, table):
        """Store a whole table (as from :meth:`read_table`), neuron 0 first."""
        p = self.params
        if len(table) != p.neurons:
            raise MbaError(f"a table for this decoder has {p.neurons} neurons, not {len(table)}")
        self.bus.wait_idle()
        self.write("TABLE_INDEX", 0)
        commit_next = self.map["TABLE_CTRL"].pack(COMMIT=1, NEXT=1)
        for neuron in table:
            valid, t, pr, c = neuron
            if len(c) != p.dims:
                raise MbaError(f"a neuron of this decoder has {p.dims} coordinates, not {len(c)}")
            self.write("TABLE_VALID", int(valid))
            self.write("TABLE_T", t)
            self.write("TABLE_PR", pr)
            for i, x in enumerate(c):
                self.write(f"TABLE_C{i}", x)
            self.write("TABLE_CTRL", commit_next)

    def registers(self):
        """The learning registers as they stand (for a checkpoint), in one batch."""
        names = ("T_INI", "T_MIN", "PR_MIN", "RATES", "PRUNE_AT", "LFSR")
        res = run_ops(self.bus, [("r", self._a[name]) for name in names])
        for name, (_, resp) in zip(names, res):
            if resp:
                raise BusError(f"read of {name} got SLVERR")
        return {name: data for name, (data, _) in zip(names, res)}

    def load_registers(self, regs):
        for name, value in regs.items():
            self.write(name, value)
