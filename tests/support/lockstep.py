"""Run several decoder backends in lockstep and check them equal, step by step.

The contract (``docs/arm-decoder.md``) is implemented twice, by the golden model and
by the RTL; :class:`Lockstep` drives every backend with the same register writes
through the firmware's driver and compares what each reports: the decode results
with their cycle counts, the learning registers, and the neuron table.
"""

from hdl.contract.model import ArmDecoderModel
from firmware.driver import ArmDecoderDriver

__all__ = ["Lockstep", "Mismatch", "EVENTS"]

#: Kinds of decode that a run should hit, counted by :meth:`Lockstep.decode`.
EVENTS = ("created", "updated", "several_active", "pruned", "full")


class Mismatch(AssertionError):
    """Two backends disagreed."""


class Lockstep:
    """Drivers over several buses of the same shape, compared after each operation.

    Parameters
    ----------
    params : DecoderParams
    buses : dict of name -> bus
        The first is the reference (usually the golden model).
    bases : dict of name -> int, optional
        The decoder's base address on a bus (a coprocessor's window); 0 if not given.
    """

    def __init__(self, params, buses, *, bases=None):
        self.params = params
        self.names = list(buses)
        bases = bases or {}
        self.drivers = {name: ArmDecoderDriver(bus, params, base=bases.get(name, 0))
                        for name, bus in buses.items()}
        self.events = dict.fromkeys(EVENTS, 0)
        self.steps = 0

    @classmethod
    def with_model(cls, params, others, *, learning=None, bases=None):
        return cls(params, {"model": ArmDecoderModel(params, learning=learning), **others},
                   bases=bases)

    def _all(self, what, fn):
        out = {name: fn(drv) for name, drv in self.drivers.items()}
        ref_name = self.names[0]
        ref = out[ref_name]
        for name, value in out.items():
            if value != ref:
                raise Mismatch(f"step {self.steps}: {what}: {ref_name} gives {ref!r}, "
                               f"{name} gives {value!r}")
        return ref

    def configure(self, learning=None, **kw):
        self._all("configure", lambda d: d.configure(learning, **kw))

    def write(self, name, value):
        return self._all(f"write {name}", lambda d: d.bus.write(d._a[name], value))

    def read(self, name):
        return self._all(f"read {name}", lambda d: d.bus.read(d._a[name]))

    def clear(self):
        self._all("clear", lambda d: d.clear())

    def decode(self, raw):
        """Decode ``raw`` on every backend; the results (cycles included) must agree."""
        r = self._all(f"decode {list(raw)}",
                      lambda d: (d.decode(raw), d.read("CYCLES"), d.read("T_INI"),
                                 d.read("LFSR"), d.read("DECODES")))
        result = r[0]
        ev = self.events
        if result.created is not None:
            ev["created"] += 1
        else:
            ev["updated"] += 1
        if len(result.active) + (result.pruned is not None) >= 2:
            ev["several_active"] += 1
        if result.pruned is not None:
            ev["pruned"] += 1
        if result.full:
            ev["full"] += 1
        self.steps += 1
        return result, r[1]

    def table(self):
        """The neuron table, equal on every backend."""
        return self._all("table", lambda d: d.read_table())

    def write_table(self, table):
        self._all("write table", lambda d: d.write_table(table))

    def registers(self):
        return self._all("registers", lambda d: d.registers())
