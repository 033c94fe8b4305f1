"""Bit-exact golden model of the ARM decoder, written from ``docs/arm-decoder.md``.

Two layers:

- :class:`ArmDecoderModel` holds the state (neuron table, learning registers, LFSR)
  and does one decode with :meth:`ArmDecoderModel.decode`; the arithmetic is the
  spec's, integer for integer.
- :class:`ArmDecoderModel` is also a register-level bus slave
  (:meth:`~ArmDecoderModel.read` / :meth:`~ArmDecoderModel.write`) with the same map,
  access rules and responses as the RTL's AXI4-Lite interface, so the firmware's
  driver talks to it exactly as to the hardware.

The model finishes a decode at once (it is never BUSY) and reports the cycle count
that the RTL takes, from the spec's formula.
"""

import functools

import numpy as np

from .lfsr import lfsr_next, lfsr_seed
from .params import (INDEX_NONE, NORM_CYCLES, NORM_FRAC, PR_ONE, RAW_BITS, SCAN_LATENCY,
                     UPDATE_LATENCY, DecoderParams, LearningParams)
from .regmap import DecodeResult, register_map

__all__ = ["ArmDecoderModel", "DecodeResult", "OKAY", "SLVERR", "decode_cycles",
           "clear_cycles", "normalise", "pipeline_cycles", "phase_cycles", "scan_rows",
           "manhattan", "is_active", "update_order", "lowest_unused", "nearest", "candidate",
           "decide", "prune_draw", "centre_update", "decay"]

OKAY = 0
SLVERR = 2


def scan_rows(params, high):
    """Words per bank that a decode scans: R = ceil(H/L) for the high-water mark H."""
    return -(-high // params.lanes)


def decode_cycles(params, updated, high=None):
    """Cycles of one decode (``docs/arm-decoder.md``, "Timing").

    ``updated`` is the number of active neurons before pruning (1 when the memory
    was full and the nearest neuron took S, 0 when a neuron was created); ``high`` is
    the high-water mark H when the decode starts (default N: a full scan), and
    R = ceil(H/L) the words per bank that the scan reads.
    """
    rows = params.depth if high is None else scan_rows(params, high)
    return pipeline_cycles(rows, updated)


def pipeline_cycles(rows, updated):
    """NORM, SCAN of ``rows`` words per bank, DECIDE and, unless a neuron was created
    (``updated`` 0), UPDATE of ``updated`` neurons:
    NORM_CYCLES + R + SCAN_LATENCY + 1 (+ u + UPDATE_LATENCY - 1 when u > 0)."""
    return sum(cycles for _, cycles in phase_cycles(rows, updated))


def phase_cycles(rows, updated):
    """The phases of a decode in order, with their cycles: ``[(name, cycles), ...]``
    (UPDATE left out when a neuron was created)."""
    phases = [("NORM", NORM_CYCLES), ("SCAN", rows + SCAN_LATENCY), ("DECIDE", 1)]
    return phases + ([("UPDATE", updated + UPDATE_LATENCY - 1)] if updated else [])


def clear_cycles(params):
    """Cycles of a CLEAR (and of the clear that follows reset): N/L."""
    return params.depth


def normalise(raw, offset, scale, width):
    """The normaliser: S = clamp(floor((x - offset) * scale / 2**12), 0, 2**W - 1)."""
    v = ((raw - offset) * scale) >> NORM_FRAC
    top = (1 << width) - 1
    return 0 if v < 0 else top if v > top else v


# One decode's arithmetic, step by step (docs/arm-decoder.md, section 5): ArmDecoderModel's
# decode() is made of these, and each RTL block is tested against its own
# (tests/hdl/test_blocks.py).

def manhattan(s, c):
    """Step 2: d(S, C) = sum_i |S_i - C_i| (``c`` may hold one row of centres per
    coordinate: then an array of distances)."""
    return sum(abs(ci - si) for si, ci in zip(s, c))


def is_active(d, t, valid):
    """Step 4's test: the neuron is in use and d < T (also on arrays)."""
    return valid & (d < t)


def update_order(active, lanes):
    """The order in which the neurons ``active`` are updated and listed: by bank
    (j mod L), then by address (j div L)."""
    return sorted(active, key=lambda j: (j % lanes, j // lanes))


def lowest_unused(valid, top, used):
    """Step 3's neuron, the lowest unused index (given that one is unused): ``top`` (H)
    when the ``used`` neurons in use are those below it."""
    return top if top < len(valid) and used == top else int(np.argmin(valid))


def nearest(d, valid):
    """The neuron in use nearest to S (lowest index on a tie), which takes S when the
    memory is full."""
    far = np.iinfo(np.int64).max
    return int(np.argmin(np.where(np.asarray(valid, dtype=bool), d, far)))


def candidate(active, pr):
    """Step 5's candidate: the active neuron of lowest Pr (lowest index on a tie)."""
    return min(active, key=lambda j: (int(pr[j]), j))


def decide(active, free, crowded):
    """What a decode does with ``active`` neurons active, ``free`` whether one is unused
    and ``crowded`` whether used >= PRUNE_AT: ``(create, full, updated, draw)``. None
    active: a create (step 3, ``updated`` 0) when one is free, else the memory is full
    and the nearest neuron is updated (``updated`` 1); otherwise the active ones are,
    and step 5 draws rnd() when several are and the memory is crowded."""
    if not active:
        return (True, False, 0, False) if free else (False, True, 1, False)
    return False, False, active, active >= 2 and crowded


def prune_draw(lfsr, pr):
    """Step 5's draw for a candidate of Pr ``pr``: the LFSR's next state, and whether
    rnd() > Pr (the candidate is pruned)."""
    lfsr = lfsr_next(lfsr)
    return lfsr, lfsr > pr


def centre_update(c, s, t, alpha_shift, cw):
    """Eq. (1) for one coordinate:
    C' = clamp(C + floor(T (S - C) / 2**(cw + alpha_shift)), 0, 2**cw - 1)."""
    v = c + ((t * (s - c)) >> (cw + alpha_shift))
    top = (1 << cw) - 1
    return 0 if v < 0 else top if v > top else v


def decay(x, floor, shift):
    """Eqs. (2) and (3) and step 5's Pr decay: x' = x - floor((x - floor) / 2**shift)."""
    return x - ((x - floor) >> shift)


def _sext(v, bits):
    v &= (1 << bits) - 1
    return v - (1 << bits) if v >> (bits - 1) else v


class ArmDecoderModel:
    """Golden model of one ARM decoder.

    Parameters
    ----------
    params : DecoderParams
        Shape and formats.
    learning : LearningParams, optional
        Reset values of the learning registers (the RTL's reset values are the
        defaults of :class:`LearningParams`).
    """

    def __init__(self, params=None, *, learning=None):
        self.params = params or DecoderParams()
        self.map = register_map(self.params)
        self._learning = learning or LearningParams()
        # Field positions of the registers every decode reads, from the map.
        st = {f.name: f.lsb for f in self.map["STATUS"].fields}
        self._st = (st["DONE"], st["CREATED"], st["PRUNED"], st["FULL"], st["USED"])
        self._ev = tuple(f.lsb for f in self.map["EVENTS"].fields)      # CREATED, PRUNED
        self._registers = self._register_table()
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self):
        """The state after the reset signal (and the clear that follows it)."""
        p = self.params
        self.c = np.zeros((p.dims, p.neurons), dtype=np.int64)   # centres, per dimension
        self.t = np.zeros(p.neurons, dtype=np.int64)
        self.pr = np.zeros(p.neurons, dtype=np.int64)
        self.valid = np.zeros(p.neurons, dtype=bool)
        self._used = 0
        self._top = 0                    # H: every neuron >= _top is unused
        regs = self._learning.registers(p)
        self.t_ini = regs["T_INI"]
        self.t_min = regs["T_MIN"]
        self.pr_min = regs["PR_MIN"]
        self.alpha_shift = regs["ALPHA_SHIFT"]
        self.gamma_shift = regs["GAMMA_SHIFT"]
        self.eta_shift = regs["ETA_SHIFT"]
        self.prune_at = regs["PRUNE_AT"]
        self.lfsr = lfsr_seed(regs["LFSR"])
        self.autostart = False
        self.irq_en = False
        self.raw = [0] * p.dims
        self.norm_offset = [0] * p.dims
        self.norm_scale = [self.map[f"NORM_SCALE{i}"].field("VALUE").init for i in range(p.dims)]
        self.table_index = 0
        self.shadow = self._load(0)
        self.decodes = 0
        self.last = DecodeResult((), None, None, False, 0, 0)
        self.done = False

    def clear(self):
        """CTRL.CLEAR: every neuron unused and zero; the registers keep their values."""
        self.c[:] = 0
        self.t[:] = 0
        self.pr[:] = 0
        self.valid[:] = False
        self._used = 0
        self._top = 0

    def configure(self, learning):
        """Load the learning registers from a :class:`LearningParams`."""
        regs = learning.registers(self.params)
        self.t_ini, self.t_min, self.pr_min = regs["T_INI"], regs["T_MIN"], regs["PR_MIN"]
        self.alpha_shift, self.gamma_shift = regs["ALPHA_SHIFT"], regs["GAMMA_SHIFT"]
        self.eta_shift, self.prune_at = regs["ETA_SHIFT"], regs["PRUNE_AT"]
        self.lfsr = lfsr_seed(regs["LFSR"])

    def neuron(self, j):
        """Neuron j as ``(valid, t, pr, (c_0, ..., c_n-1))``."""
        return (bool(self.valid[j]), int(self.t[j]), int(self.pr[j]),
                tuple(int(x) for x in self.c[:, j]))

    def set_neuron(self, j, valid, t, pr, c):
        p = self.params
        was = bool(self.valid[j])
        self.valid[j] = bool(valid)
        self.t[j] = t & ((1 << p.tw) - 1)
        self.pr[j] = pr & PR_ONE
        for i in range(p.dims):
            self.c[i, j] = c[i] & ((1 << p.cw) - 1)
        self._used += int(bool(valid)) - int(was)
        if valid and j >= self._top:
            self._top = j + 1

    def _load(self, j):
        return list(self.neuron(j))

    # ------------------------------------------------------------------ decode
    def normalised(self, raw=None):
        """The normaliser's outputs S_i (W bits) of the raw inputs ``raw`` (stored in the
        INPUT registers first), or of those already there."""
        p = self.params
        if raw is not None:
            if len(raw) != p.dims:
                raise ValueError(f"decode needs {p.dims} raw inputs, got {len(raw)}")
            self.raw = [_sext(int(x), RAW_BITS) for x in raw]
        return [normalise(x, off, k, p.width)
                for x, off, k in zip(self.raw, self.norm_offset, self.norm_scale)]

    def decode(self, raw=None):
        """One decode of the raw inputs (or of those in the INPUT registers).

        Returns
        -------
        DecodeResult
        """
        p = self.params
        fc, cw = p.centre_frac, p.cw
        s = [v << fc for v in self.normalised(raw)]

        top = self._top
        c, t, pr, valid = self.c, self.t, self.pr, self.valid
        # Step 2: Manhattan distance to every neuron; step 4's test d < T.
        d = manhattan(s, c[:, :top])
        act = update_order(np.flatnonzero(is_active(d, t[:top], valid[:top])).tolist(),
                           p.lanes)
        used = self._used

        created = pruned = None
        create, full, updated, draw = decide(len(act), used < p.neurons,
                                             used >= self.prune_at)
        if create:
            # Step 3: a new neuron at the lowest unused index.
            j = lowest_unused(valid, top, used)
            for i in range(p.dims):
                c[i, j] = s[i]
            t[j] = self.t_ini
            pr[j] = PR_ONE
            valid[j] = True
            self._used += 1
            if j >= self._top:
                self._top = j + 1
            created = j
            result_active = (j,)
        else:
            if full:
                # Memory full: the nearest neuron (lowest index on a tie) takes S.
                act = [nearest(d, valid[:top])]
            # Step 5: pruning decision, from the Pr values before this decode.
            if draw:
                cand = candidate(act, pr)
                self.lfsr, prune = prune_draw(self.lfsr, int(pr[cand]))
                if prune:
                    pruned = cand
            # Step 4: eqs. (1) and (2) for every active neuron, Pr decay of step 5.
            g, e = self.gamma_shift, self.eta_shift
            for j in act:
                if j == pruned:
                    valid[j] = False
                    t[j] = pr[j] = 0
                    c[:, j] = 0
                    self._used -= 1
                    continue
                tj = int(t[j])
                for i in range(p.dims):
                    c[i, j] = centre_update(int(c[i, j]), s[i], tj, self.alpha_shift, cw)
                t[j] = decay(tj, self.t_min, g)
                if updated >= 2:
                    pr[j] = decay(int(pr[j]), self.pr_min, e)
            # Eq. (3), once per decode in which step 4 ran.
            self.t_ini = decay(self.t_ini, self.t_min, g)
            result_active = tuple(act) if pruned is None else \
                tuple(j for j in act if j != pruned)
        self.decodes = (self.decodes + 1) & 0xFFFFFFFF
        self.last = DecodeResult(result_active, created, pruned, full, used,
                                 decode_cycles(p, updated, top))
        self.done = True
        return self.last

    # ------------------------------------------------------------------ bus slave
    def wait_idle(self):
        """The model finishes every operation at once: nothing to wait for."""

    def read(self, addr):
        """An AXI4-Lite read: ``(data, resp)``."""
        entry = self._registers.get(addr)
        if entry is None:
            return 0, SLVERR
        return entry[1](), OKAY

    def write(self, addr, data, strb=0xF):
        """An AXI4-Lite write: ``resp``. Errors change nothing (the map's access rules:
        unmapped, ``ro``, partial strobes, a field's ``limit``)."""
        entry = self._registers.get(addr)
        data &= 0xFFFFFFFF
        if entry is None or entry[2] is None or strb != 0xF or not entry[0].accepts(data):
            return SLVERR
        return entry[2](data)

    def _write_input(self, k, data):
        """INPUTk: raw inputs 2k (bits 15:0) and 2k+1 (31:16), signed; AUTOSTART."""
        p = self.params
        self.raw[2 * k] = _sext(data, RAW_BITS)
        if 2 * k + 1 < p.dims:
            self.raw[2 * k + 1] = _sext(data >> 16, RAW_BITS)
        if self.autostart and k == p.input_words - 1:
            self.decode()

    def _read_status(self):
        last = self.last
        done, created, pruned, full, used = self._st
        return ((int(self.done) << done) | ((last.created is not None) << created)
                | ((last.pruned is not None) << pruned) | (int(last.full) << full)
                | (last.used << used))

    def _read_events(self):
        last = self.last
        c = INDEX_NONE if last.created is None else last.created
        q = INDEX_NONE if last.pruned is None else last.pruned
        return (c << self._ev[0]) | (q << self._ev[1])

    def _read_active(self, k):
        a = self.last.active
        lo = a[2 * k] if 2 * k < len(a) else INDEX_NONE
        hi = a[2 * k + 1] if 2 * k + 1 < len(a) else INDEX_NONE
        return lo | (hi << 16)

    def _register_table(self):
        """One dispatch table by offset: ``offset -> (register, read(), write(word) ->
        resp)``.

        Readers and writers are chosen by the register's kind and get its index (its
        element of an array: ``INPUT3`` is kind ``INPUT``, index 3; see
        :class:`~.regmap.Register`); a writer gets the written fields. A register of
        constants and strobes only reads its constants (ID, CONFIG*, TABLE_CTRL: 0).
        ``ro`` registers have no writer (a write gets SLVERR). A register of the map
        that this table does not know fails here, when the model is built.
        """
        m = self.map
        readers = {
            "CTRL": lambda k: m["CTRL"].pack(AUTOSTART=int(self.autostart),
                                             IRQ_EN=int(self.irq_en)),
            "STATUS": lambda k: self._read_status(),
            "RESULT": lambda k: m["RESULT"].pack(COUNT=len(self.last.active)),
            "EVENTS": lambda k: self._read_events(),
            "CYCLES": lambda k: self.last.cycles,
            "LFSR": lambda k: self.lfsr,
            "T_INI": lambda k: self.t_ini,
            "T_MIN": lambda k: self.t_min,
            "PR_MIN": lambda k: self.pr_min,
            "RATES": lambda k: m["RATES"].pack(ALPHA_SHIFT=self.alpha_shift,
                                               GAMMA_SHIFT=self.gamma_shift,
                                               ETA_SHIFT=self.eta_shift),
            "PRUNE_AT": lambda k: self.prune_at,
            "DECODES": lambda k: self.decodes,
            "TABLE_INDEX": lambda k: self.table_index,
            "TABLE_VALID": lambda k: int(self.shadow[0]),
            "TABLE_T": lambda k: self.shadow[1],
            "TABLE_PR": lambda k: self.shadow[2],
            "TABLE_C": lambda k: self.shadow[3][k],
            "INPUT": self._read_input,
            "NORM_OFFSET": lambda k: self.norm_offset[k] & 0xFFFF,
            "NORM_SCALE": lambda k: self.norm_scale[k],
            "ACTIVE": self._read_active,
        }

        def setter(attr, fname="VALUE"):
            def write(k, val, data):
                setattr(self, attr, val[fname])
                return OKAY
            return write

        def shadow_setter(slot, fname="VALUE", cast=int):
            def write(k, val, data):
                self.shadow[slot] = cast(val[fname])
                return OKAY
            return write

        def element_setter(attr):
            def write(k, val, data):
                getattr(self, attr)[k] = val["VALUE"]
                return OKAY
            return write

        writers = {
            "CTRL": self._write_ctrl,
            "LFSR": self._write_lfsr,
            "T_INI": setter("t_ini"),
            "T_MIN": setter("t_min"),
            "PR_MIN": setter("pr_min"),
            "RATES": self._write_rates,
            "PRUNE_AT": setter("prune_at"),
            "TABLE_INDEX": self._write_table_index,
            "TABLE_CTRL": self._write_table_ctrl,
            "TABLE_VALID": shadow_setter(0, "VALID", bool),
            "TABLE_T": shadow_setter(1),
            "TABLE_PR": shadow_setter(2),
            "TABLE_C": self._write_table_c,
            "INPUT": lambda k, val, data: self._write_input(k, data) or OKAY,
            "NORM_OFFSET": element_setter("norm_offset"),
            "NORM_SCALE": element_setter("norm_scale"),
        }

        def bind_write(r):
            if r.access == "ro":
                return None
            write = writers[r.kind]
            return lambda data: write(r.index, r.unpack(data), data)

        def bind_read(r):
            if all(f.action in ("const", "strobe") for f in r.fields):
                return r.constant
            return functools.partial(readers[r.kind], r.index)

        return {r.offset: (r, bind_read(r), bind_write(r)) for r in m}

    def _write_ctrl(self, k, val, data):
        self.autostart = bool(val["AUTOSTART"])
        self.irq_en = bool(val["IRQ_EN"])
        if val["CLEAR"]:
            self.clear()
        elif val["START"]:
            self.decode()
        return OKAY

    def _write_lfsr(self, k, val, data):
        self.lfsr = lfsr_seed(data)
        return OKAY

    def _write_rates(self, k, val, data):
        self.alpha_shift, self.gamma_shift = val["ALPHA_SHIFT"], val["GAMMA_SHIFT"]
        self.eta_shift = val["ETA_SHIFT"]
        return OKAY

    def _write_table_index(self, k, val, data):
        self.table_index = val["INDEX"]
        self.shadow = self._load(self.table_index)
        return OKAY

    def _write_table_ctrl(self, k, val, data):
        if val["COMMIT"]:
            v, t, pr, c = self.shadow
            self.set_neuron(self.table_index, v, t, pr, c)
        if val["NEXT"]:
            self.table_index = (self.table_index + 1) % self.params.neurons
            self.shadow = self._load(self.table_index)
        return OKAY

    def _write_table_c(self, k, val, data):
        c = list(self.shadow[3])
        c[k] = val["VALUE"]
        self.shadow[3] = tuple(c)
        return OKAY

    def _read_input(self, k):
        word = self.raw[2 * k] & 0xFFFF
        if 2 * k + 1 < self.params.dims:
            word |= (self.raw[2 * k + 1] & 0xFFFF) << 16
        return word
