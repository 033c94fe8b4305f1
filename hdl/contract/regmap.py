"""The ARM decoder's register map: the one definition that the RTL's bus interface,
the firmware's driver, the docs and the tests all read.

A decoder occupies a 4 KiB window of 32-bit registers on an AXI4-Lite bus (byte
addresses, word aligned). ``register_map(params)`` gives the registers of a decoder
of shape ``params``; arrays (one register per input dimension or per pair of
neurons) have as many elements as the shape needs, and every other address in the
window is unmapped (a read or write there gets SLVERR and changes nothing).

Access rules, enforced by the RTL and the golden model alike:

- ``ro`` registers: a write is an error (SLVERR), nothing changes.
- while STATUS.BUSY is set every write is an error, nothing changes; reads work.
- writes honour no byte strobes below a whole register: WSTRB must be 0b1111 or
  the write is an error.
- a field with a ``limit``: a write of ``limit`` or more to it is an error, nothing
  changes (TABLE_INDEX: N).

Each field has an ``action`` (:data:`ACTIONS`), what a read returns and what a write
does; the RTL's register file (``hdl.rtl.registers``) is generated from these, and the
golden model reads the constants, the strobes and the limits from them too.
"""

from dataclasses import dataclass, field, replace

from .params import NORM_FRAC, PR_BITS, RAW_BITS, SCALE_BITS, SHIFT_BITS, DecoderParams

__all__ = ["ACTIONS", "Field", "Register", "RegisterMap", "register_map", "WINDOW_BYTES",
           "GLOBAL_BASE",
           "ID_VALUE", "COPRO_ID", "GLOBAL_REGISTERS", "GLOBAL_ADDR", "DecodeResult"]

#: Bytes of one decoder's register window.
WINDOW_BYTES = 0x1000
#: Base of the coprocessor's global window (its last 4 KiB, ``hdl.rtl.coprocessor``).
GLOBAL_BASE = 0xF000
#: Contents of the coprocessor's global ID register: ASCII "MBA1".
COPRO_ID = 0x4D424131
#: The coprocessor's global window: offset -> (name, access, meaning).
GLOBAL_REGISTERS = {
    0x000: ("ID", "ro", 'Identification: 0x4D424131, ASCII "MBA1".'),
    0x004: ("CONFIG", "ro", "DECODERS [7:0]: K, the number of decoders; "
                            "WINDOW_BITS [15:8]: 12, decoder k's window is at k << 12."),
    0x008: ("START", "rw", "Write bit k = 1: decoder k starts a decode of its INPUT, as its "
                           "CTRL.START would; the selected decoders start in the same cycle. "
                           "SLVERR and no start if a selected decoder is busy. Reads as 0."),
    0x00C: ("STATUS", "ro", "IRQ [14:0]: decoder k's irq line (its STATUS.DONE and "
                            "CTRL.IRQ_EN); BUSY [30:16]: decoder k's STATUS.BUSY."),
}
#: Byte address of each global register, by name.
GLOBAL_ADDR = {name: GLOBAL_BASE + off for off, (name, _, _) in GLOBAL_REGISTERS.items()}
#: Contents of the ID register: ASCII "ARM1".
ID_VALUE = 0x41524D31


#: What a field is, from the bus's side: action -> meaning.
ACTIONS = {
    "stored": "held by the register file: a read returns the last value written (or, "
              "for a volatile field, set by the hardware since)",
    "strobe": "a write of 1 is a one-cycle pulse to the hardware; reads as 0",
    "const": "a constant of the decoder's shape (its value); writes are not allowed",
    "status": "read-only, the hardware's value",
    "port": "held by the hardware: a read returns its value, a write hands it the data "
            "(the LFSR: 0 stores 1; TABLE_*: the shadow, replaced by a table load)",
}


@dataclass(frozen=True)
class Field:
    """One field of a register.

    ``action`` (:data:`ACTIONS`; default: ``stored`` in an ``rw`` register, ``status``
    in an ``ro`` one); ``value``: a ``const`` field's value; ``init``: a ``stored``
    field's reset value; ``limit``: a write of this value or more is refused;
    ``volatile``: the hardware changes a ``stored`` field too (T_INI's decay, TABLE_INDEX
    stepped by TABLE_CTRL.NEXT); ``loads``: the write (of 1, for a strobe) loads the
    table shadow from memory, two cycles more (``docs/arm-decoder.md``, "Timing").
    """

    name: str
    lsb: int
    width: int
    doc: str
    signed: bool = False
    action: str = ""
    value: int = 0
    init: int = 0
    limit: object = None
    volatile: bool = False
    loads: bool = False

    def __post_init__(self):
        if self.action and self.action not in ACTIONS:
            raise ValueError(f"field {self.name}: action must be one of {', '.join(ACTIONS)}, "
                             f"not {self.action!r}")

    @property
    def storage_width(self):
        """Bits that hold a stored field: its width, or those of ``limit - 1``."""
        if self.limit is None:
            return self.width
        return max(1, (self.limit - 1).bit_length())

    @property
    def mask(self):
        return ((1 << self.width) - 1) << self.lsb

    def get(self, word):
        v = (word >> self.lsb) & ((1 << self.width) - 1)
        if self.signed and v >> (self.width - 1):
            v -= 1 << self.width
        return v

    def put(self, word, value):
        return (word & ~self.mask) | ((value << self.lsb) & self.mask)


@dataclass(frozen=True)
class Register:
    """One 32-bit register of the map.

    ``kind`` and ``index`` say which register it is without parsing its name: an
    element of an array (``INPUT3``) has the array's kind (``INPUT``) and its index
    (3); any other register is its own kind, index 0. Whatever implements the map
    (the golden model, the RTL) dispatches on them, by offset.
    """

    name: str
    offset: int
    access: str          # "rw" | "ro"
    doc: str
    fields: tuple = field(default_factory=tuple)
    kind: str = ""
    index: int = 0
    window: bool = False

    #: Actions a field of an ``rw`` / ``ro`` register may have.
    _ACTIONS = {"rw": ("stored", "strobe", "port"), "ro": ("const", "status")}

    def __post_init__(self):
        if not self.kind:
            object.__setattr__(self, "kind", self.name)
        default = "stored" if self.access == "rw" else "status"
        fields = tuple(f if f.action else replace(f, action=default) for f in self.fields)
        object.__setattr__(self, "fields", fields)
        for f in fields:
            if f.action not in self._ACTIONS[self.access]:
                raise ValueError(f"{self.name}.{f.name}: an {self.access} register has no "
                                 f"{f.action} field")
            if (f.volatile or f.limit is not None) and f.action != "stored":
                raise ValueError(f"{self.name}.{f.name}: only a stored field is volatile or "
                                 "limited")
        if self.window and self.access != "ro":
            raise ValueError(f"{self.name}: a window is read-only")

    @property
    def in_array(self):
        return self.kind != self.name

    def field(self, name):
        for f in self.fields:
            if f.name == name:
                return f
        raise KeyError(f"{self.name} has no field {name}")

    def pack(self, **values):
        word = 0
        for name, v in values.items():
            word = self.field(name).put(word, v)
        return word

    def unpack(self, word):
        return {f.name: f.get(word) for f in self.fields}

    def constant(self):
        """The word a register of ``const`` fields reads (the others' bits 0)."""
        return self.pack(**{f.name: f.value for f in self.fields if f.action == "const"})

    def accepts(self, word):
        """A write of ``word`` passes every field's ``limit``."""
        return all(f.get(word) < f.limit for f in self.fields if f.limit is not None)


class RegisterMap:
    """Registers of one decoder, by name and by offset."""

    def __init__(self, registers):
        self.registers = tuple(sorted(registers, key=lambda r: r.offset))
        self.by_name = {r.name: r for r in self.registers}
        self.by_offset = {r.offset: r for r in self.registers}
        assert len(self.by_name) == len(self.registers)
        assert len(self.by_offset) == len(self.registers)

    def __getitem__(self, name):
        return self.by_name[name]

    def __iter__(self):
        return iter(self.registers)

    def addr(self, name):
        return self.by_name[name].offset

    def markdown(self):
        """The map as a Markdown table; arrays (``INPUT0``, ``INPUT1``, ...) as one row."""
        groups = []
        index = {}
        for r in self.registers:
            base = r.kind if r.in_array else None
            if base and base in index:
                groups[index[base]][1].append(r)
            else:
                if base:
                    index[base] = len(groups)
                groups.append((base, [r]))
        rows = ["| offset | register | access | fields | meaning |",
                "|---|---|---|---|---|"]
        for base, regs in groups:
            r = regs[0]
            fs = "; ".join(
                f"`{f.name}` [{f.lsb + f.width - 1}:{f.lsb}]" if f.width > 1 else
                f"`{f.name}` [{f.lsb}]" for f in r.fields)
            doc = r.doc
            fdocs = " ".join(f"{f.name}: {f.doc}" for f in r.fields if f.doc)
            if fdocs:
                doc = f"{doc} {fdocs}"
            if base:
                default_step = 8 if base.startswith("NORM") else 4
                step = regs[1].offset - r.offset if len(regs) > 1 else default_step
                name = f"{base}{{k}}"
                offset = f"0x{r.offset:03X} + {step}k"
                doc = f"{doc} (k = 0..{len(regs) - 1})"
            else:
                name, offset = r.name, f"0x{r.offset:03X}"
            rows.append(f"| {offset} | {name} | {r.access} | {fs} | {doc} |")
        return "\n".join(rows) + "\n"


# Fixed offsets; arrays start at a base and step by 4 (NORM: by 8).
OFF_TABLE_C = 0x060
OFF_INPUT = 0x080
OFF_NORM = 0x0C0
OFF_ACTIVE = 0x800


def register_map(params=None):
    """The register map of a decoder of shape ``params`` (:class:`DecoderParams`)."""
    p = params or DecoderParams()
    tw, cw = p.tw, p.cw
    R, F = Register, Field
    regs = [
        R("ID", 0x000, "ro", "Identification.",
          (F("ID", 0, 32, '0x41524D31, ASCII "ARM1".', action="const", value=ID_VALUE),)),
        R("CONFIG0", 0x004, "ro", "Shape of this decoder.",
          (F("NEURONS", 0, 16, "N.", action="const", value=p.neurons),
           F("DIMS", 16, 8, "n.", action="const", value=p.dims),
           F("LANES", 24, 8, "L.", action="const", value=p.lanes))),
        R("CONFIG1", 0x008, "ro", "Number formats of this decoder.",
          (F("WIDTH", 0, 8, "W, bits of a normalised input.", action="const", value=p.width),
           F("CENTRE_FRAC", 8, 8, "F_C, centre fraction bits below the input LSB.",
             action="const", value=p.centre_frac),
           F("T_BITS", 16, 8, "Bits of T, T_ini, T_min and a distance.", action="const",
             value=tw))),
        R("CTRL", 0x00C, "rw", "Control. START and CLEAR read as 0.",
          (F("START", 0, 1, "Write 1: decode the inputs in INPUT.", action="strobe"),
           F("CLEAR", 1, 1, "Write 1: mark every neuron unused and zero the table (N/L cycles).",
             action="strobe"),
           F("AUTOSTART", 2, 1, "1: a write to the last INPUT word starts a decode."),
           F("IRQ_EN", 3, 1, "1: the irq output follows STATUS.DONE."))),
        R("STATUS", 0x010, "ro", "State and outcome of the last decode.",
          (F("BUSY", 0, 1, "A decode or a clear is running."),
           F("DONE", 1, 1, "The last decode finished; cleared when the next starts."),
           F("CREATED", 2, 1, "The last decode created a neuron (step 3)."),
           F("PRUNED", 3, 1, "The last decode pruned a neuron (step 5)."),
           F("FULL", 4, 1, "No neuron covered S and the memory was full: the nearest neuron "
                           "took S."),
           F("USED", 16, 16, "Neurons in use when the last decode scanned the memory."))),
        R("RESULT", 0x014, "ro", "Size of the active set U of the last decode.",
          (F("COUNT", 0, 16, "Active neurons (after pruning); their indices are in ACTIVE."),)),
        R("EVENTS", 0x018, "ro", "Neurons the last decode created and pruned (0xFFFF: none).",
          (F("CREATED", 0, 16, "Index of the new neuron."),
           F("PRUNED", 16, 16, "Index of the pruned neuron."))),
        R("CYCLES", 0x01C, "ro", "Clock cycles the last decode took, START to DONE.",
          (F("CYCLES", 0, 32, ""),)),
        R("LFSR", 0x020, "rw",
          "State of the 16-bit LFSR that stands for rnd(); a write of 0 stores 1.",
          (F("STATE", 0, 16, "", action="port"),)),
        R("T_INI", 0x024, "rw", "T_ini, the threshold of a new neuron; eq. (3) decays it.",
          (F("VALUE", 0, tw, "", volatile=True),)),
        R("T_MIN", 0x028, "rw", "T_min of eqs. (2) and (3).", (F("VALUE", 0, tw, ""),)),
        R("PR_MIN", 0x02C, "rw", "Pr_min of step 5.", (F("VALUE", 0, PR_BITS, ""),)),
        R("RATES", 0x030, "rw", "The rates of eqs. (1)-(3) and step 5 as shifts: rate = 2**-shift.",
          (F("ALPHA_SHIFT", 0, SHIFT_BITS, "alpha, eq. (1)."),
           F("GAMMA_SHIFT", 8, SHIFT_BITS, "gamma, eqs. (2), (3)."),
           F("ETA_SHIFT", 16, SHIFT_BITS, "eta, step 5."))),
        R("PRUNE_AT", 0x034, "rw",
          "Pruning runs only while at least this many neurons are in use (0: always).",
          (F("VALUE", 0, 16, ""),)),
        R("DECODES", 0x038, "ro", "Decodes since reset (wraps).", (F("VALUE", 0, 32, ""),)),
        R("TABLE_INDEX", 0x040, "rw",
          "Neuron that the TABLE_* registers show; a write (< N) loads them from memory.",
          (F("INDEX", 0, 16, "", limit=p.neurons, volatile=True, loads=True),)),
        R("TABLE_CTRL", 0x044, "rw", "Table access. Reads as 0.",
          (F("COMMIT", 0, 1, "Write 1: store TABLE_* into the neuron at TABLE_INDEX.",
             action="strobe"),
           F("NEXT", 1, 1,
             "Write 1: then step TABLE_INDEX by one (wrapping) and load TABLE_* from it.",
             action="strobe", loads=True))),
        R("TABLE_VALID", 0x048, "rw", "Neuron in use.", (F("VALID", 0, 1, "", action="port"),)),
        R("TABLE_T", 0x04C, "rw", "Threshold T_j.", (F("VALUE", 0, tw, "", action="port"),)),
        R("TABLE_PR", 0x050, "rw", "Deactivation parameter Pr_j.",
          (F("VALUE", 0, PR_BITS, "", action="port"),)),
    ]
    for i in range(p.dims):
        regs.append(R(f"TABLE_C{i}", OFF_TABLE_C + 4 * i, "rw", "Centre coordinate C_j,k.",
                      (F("VALUE", 0, cw, "", action="port"),), kind="TABLE_C", index=i))
    for k in range(p.input_words):
        fs = [F("LO", 0, RAW_BITS, "raw input 2k (signed).", signed=True)]
        if 2 * k + 1 < p.dims:
            fs.append(F("HI", 16, RAW_BITS, "raw input 2k+1 (signed).", signed=True))
        regs.append(R(f"INPUT{k}", OFF_INPUT + 4 * k, "rw", "Raw inputs, two per word.", tuple(fs),
                      kind="INPUT", index=k))
    for i in range(p.dims):
        regs.append(R(f"NORM_OFFSET{i}", OFF_NORM + 8 * i, "rw",
                      "Normaliser offset of input k (signed).",
                      (F("VALUE", 0, RAW_BITS, "", signed=True),), kind="NORM_OFFSET", index=i))
        regs.append(R(f"NORM_SCALE{i}", OFF_NORM + 8 * i + 4, "rw",
                      "Normaliser gain of input k, 12 fraction bits (unsigned).",
                      (F("VALUE", 0, SCALE_BITS, "", init=1 << NORM_FRAC),), kind="NORM_SCALE",
                      index=i))
    for k in range(p.active_words):
        regs.append(R(f"ACTIVE{k}", OFF_ACTIVE + 4 * k, "ro",
                      "Active neuron indices 2k and 2k+1 of the last decode (0xFFFF past COUNT).",
                      (F("LO", 0, 16, ""), F("HI", 16, 16, "")), kind="ACTIVE", index=k,
                      window=True))
    return RegisterMap(regs)


@dataclass(frozen=True, slots=True)
class DecodeResult:
    """What one decode reports: the contents of STATUS, EVENTS, CYCLES and ACTIVE*
    after DONE (the golden model returns it, the driver reads it back).

    Attributes
    ----------
    active : tuple of int
        The active set U after pruning, in register order (bank-major: by j mod L,
        then j div L; ascending when L = 1). A created neuron is active.
    created : int or None
        Index of the neuron created by step 3.
    pruned : int or None
        Index of the neuron pruned by step 5.
    full : bool
        No neuron covered S and the memory was full: the nearest neuron took S.
    used : int
        Neurons in use when the memory was scanned (before this decode's changes).
    cycles : int
        Clock cycles from START to DONE.
    """

    active: tuple
    created: object
    pruned: object
    full: bool
    used: int
    cycles: int
