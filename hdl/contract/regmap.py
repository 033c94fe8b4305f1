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
"""

from dataclasses import dataclass, field

from .params import DecoderParams, PR_BITS, RAW_BITS, SCALE_BITS, SHIFT_BITS

__all__ = ["Field", "Register", "RegisterMap", "register_map", "WINDOW_BYTES", "GLOBAL_BASE",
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


@dataclass(frozen=True)
class Field:
    name: str
    lsb: int
    width: int
    doc: str
    signed: bool = False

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

    def __post_init__(self):
        if not self.kind:
            object.__setattr__(self, "kind", self.name)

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
                step = regs[1].offset - r.offset if len(regs) > 1 else (8 if base.startswith("NORM") else 4)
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
          (F("ID", 0, 32, '0x41524D31, ASCII "ARM1".'),)),
        R("CONFIG0", 0x004, "ro", "Shape of this decoder.",
          (F("NEURONS", 0, 16, "N."), F("DIMS", 16, 8, "n."), F("LANES", 24, 8, "L."))),
        R("CONFIG1", 0x008, "ro", "Number formats of this decoder.",
          (F("WIDTH", 0, 8, "W, bits of a normalised input."),
           F("CENTRE_FRAC", 8, 8, "F_C, centre fraction bits below the input LSB."),
           F("T_BITS", 16, 8, "Bits of T, T_ini, T_min and a distance."))),
        R("CTRL", 0x00C, "rw", "Control. START and CLEAR read as 0.",
          (F("START", 0, 1, "Write 1: decode the inputs in INPUT."),
           F("CLEAR", 1, 1, "Write 1: mark every neuron unused and zero the table (N/L cycles)."),
           F("AUTOSTART", 2, 1, "1: a write to the last INPUT word starts a decode."),
           F("IRQ_EN", 3, 1, "1: the irq output follows STATUS.DONE."))),
        R("STATUS", 0x010, "ro", "State and outcome of the last decode.",
          (F("BUSY", 0, 1, "A decode or a clear is running."),
           F("DONE", 1, 1, "The last decode finished; cleared when the next starts."),
           F("CREATED", 2, 1, "The last decode created a neuron (step 3)."),
           F("PRUNED", 3, 1, "The last decode pruned a neuron (step 5)."),
           F("FULL", 4, 1, "No neuron covered S and the memory was full: the nearest neuron took S."),
           F("USED", 16, 16, "Neurons in use when the last decode scanned the memory."))),
        R("RESULT", 0x014, "ro", "Size of the active set U of the last decode.",
          (F("COUNT", 0, 16, "Active neurons (after pruning); their indices are in ACTIVE."),)),
        R("EVENTS", 0x018, "ro", "Neurons the last decode created and pruned (0xFFFF: none).",
          (F("CREATED", 0, 16, "Index of the new neuron."),
           F("PRUNED", 16, 16, "Index of the pruned neuron."))),
        R("CYCLES", 0x01C, "ro", "Clock cycles the last decode took, START to DONE.",
          (F("CYCLES", 0, 32, ""),)),
        R("LFSR", 0x020, "rw", "State of the 16-bit LFSR that stands for rnd(); a write of 0 stores 1.",
          (F("STATE", 0, 16, ""),)),
        R("T_INI", 0x024, "rw", "T_ini, the threshold of a new neuron; eq. (3) decays it.",
          (F("VALUE", 0, tw, ""),)),
        R("T_MIN", 0x028, "rw", "T_min of eqs. (2) and (3).", (F("VALUE", 0, tw, ""),)),
        R("PR_MIN", 0x02C, "rw", "Pr_min of step 5.", (F("VALUE", 0, PR_BITS, ""),)),
        R("RATES", 0x030, "rw", "The rates of eqs. (1)-(3) and step 5 as shifts: rate = 2**-shift.",
          (F("ALPHA_SHIFT", 0, SHIFT_BITS, "alpha, eq. (1)."),
           F("GAMMA_SHIFT", 8, SHIFT_BITS, "gamma, eqs. (2), (3)."),
           F("ETA_SHIFT", 16, SHIFT_BITS, "eta, step 5."))),
        R("PRUNE_AT", 0x034, "rw", "Pruning runs only while at least this many neurons are in use (0: always).",
          (F("VALUE", 0, 16, ""),)),
        R("DECODES", 0x038, "ro", "Decodes since reset (wraps).", (F("VALUE", 0, 32, ""),)),
        R("TABLE_INDEX", 0x040, "rw", "Neuron that the TABLE_* registers show; a write (< N) loads them from memory.",
          (F("INDEX", 0, 16, ""),)),
        R("TABLE_CTRL", 0x044, "rw", "Table access. Reads as 0.",
          (F("COMMIT", 0, 1, "Write 1: store TABLE_* into the neuron at TABLE_INDEX."),
           F("NEXT", 1, 1, "Write 1: then step TABLE_INDEX by one (wrapping) and load TABLE_* from it."))),
        R("TABLE_VALID", 0x048, "rw", "Neuron in use.", (F("VALID", 0, 1, ""),)),
        R("TABLE_T", 0x04C, "rw", "Threshold T_j.", (F("VALUE", 0, tw, ""),)),
        R("TABLE_PR", 0x050, "rw", "Deactivation parameter Pr_j.", (F("VALUE", 0, PR_BITS, ""),)),
    ]
    for i in range(p.dims):
        regs.append(R(f"TABLE_C{i}", OFF_TABLE_C + 4 * i, "rw", "Centre coordinate C_j,k.",
                      (F("VALUE", 0, cw, ""),), kind="TABLE_C", index=i))
    for k in range(p.input_words):
        fs = [F("LO", 0, RAW_BITS, "raw input 2k (signed).", signed=True)]
        if 2 * k + 1 < p.dims:
            fs.append(F("HI", 16, RAW_BITS, "raw input 2k+1 (signed).", signed=True))
        regs.append(R(f"INPUT{k}", OFF_INPUT + 4 * k, "rw", "Raw inputs, two per word.", tuple(fs),
                      kind="INPUT", index=k))
    for i in range(p.dims):
        regs.append(R(f"NORM_OFFSET{i}", OFF_NORM + 8 * i, "rw", "Normaliser offset of input k (signed).",
                      (F("VALUE", 0, RAW_BITS, "", signed=True),), kind="NORM_OFFSET", index=i))
        regs.append(R(f"NORM_SCALE{i}", OFF_NORM + 8 * i + 4, "rw",
                      "Normaliser gain of input k, 12 fraction bits (unsigned).",
                      (F("VALUE", 0, SCALE_BITS, ""),), kind="NORM_SCALE", index=i))
    for k in range(p.active_words):
        regs.append(R(f"ACTIVE{k}", OFF_ACTIVE + 4 * k, "ro",
                      "Active neuron indices 2k and 2k+1 of the last decode (0xFFFF past COUNT).",
                      (F("LO", 0, 16, ""), F("HI", 16, 16, "")), kind="ACTIVE", index=k))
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
