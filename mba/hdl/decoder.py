"""``ArmDecoder``: the ARM decoder of Fig. 4 behind an AXI4-Lite slave.

Blocks: parameter and input-vector registers (here, decoded from the one register
map in :mod:`mba.decoder.regmap`), :class:`~.normaliser.Normaliser`,
:class:`~.neuron_unit.NeuronUnit`, :class:`~.memory.NeuronMemory`,
:class:`~.control.ControlUnit`, and the n multipliers that the normaliser and the
centre-update unit share.

:class:`DecoderCore` is the decoder behind the internal register bus; :class:`ArmDecoder`
puts an :class:`~.bus.AxiLiteSlave` in front of it. A coprocessor
(:mod:`.coprocessor`) puts one AXI4-Lite slave in front of several cores.
"""

from amaranth import *
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from ..decoder.lfsr import lfsr_seed
from ..decoder.params import (INDEX_NONE, NORM_FRAC, PR_BITS, RAW_BITS, SCALE_BITS,
                              SHIFT_BITS, DecoderParams, LearningParams)
from ..decoder.regmap import ID_VALUE, OFF_ACTIVE, WINDOW_BYTES, register_map
from .bus import AxiLiteSignature, AxiLiteSlave, RegisterBusSignature
from .control import ControlUnit, Phase
from .memory import NeuronLayout, NeuronMemory
from .neuron_unit import NeuronUnit
from .normaliser import Normaliser

__all__ = ["ArmDecoder", "DecoderCore", "ADDR_WIDTH"]

#: Byte-address bits of one decoder's window.
ADDR_WIDTH = (WINDOW_BYTES - 1).bit_length()


def _check(params, learning):
    if params is None:
        params = DecoderParams()
    if not isinstance(params, DecoderParams):
        raise TypeError(f"params must be a DecoderParams, not {params!r}")
    if learning is not None and not isinstance(learning, LearningParams):
        raise TypeError(f"learning must be a LearningParams, not {learning!r}")
    return params, learning or LearningParams()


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
    """One ARM decoder behind the internal register bus (:data:`~.bus.RegisterBusSignature`).

    A request is acknowledged one cycle after it is seen (two for a table load), as
    in ``docs/arm-decoder.md``, "Timing". ``bus.rdata`` and ``bus.err`` are zero
    except in the acknowledge cycle, so that a coprocessor can OR several cores'.

    Parameters
    ----------
    params : DecoderParams
    learning : LearningParams, optional

    Attributes
    ----------
    bus : In(RegisterBusSignature(12))
    start : In(1)
        Start a decode, as CTRL.START does (ignored while busy); the coprocessor's
        START register drives it. Not while a request of ``bus`` is in progress (the
        coprocessor's one bus guarantees that: START is a request of its own).
    irq : Out(1)
    busy : Out(1)
    """

    def __init__(self, params=None, *, learning=None):
        self.params, self.learning = _check(params, learning)
        self.regmap = register_map(self.params)
        super().__init__({
            "bus": In(RegisterBusSignature(ADDR_WIDTH)),
            "start": In(1),
            "irq": Out(1),
            "busy": Out(1),
        })

    def elaborate(self, platform):
        m = Module()
        p = self.params
        rm = self.regmap
        n, L, ib = p.dims, p.lanes, p.index_bits
        lb = p.lane_bits
        reset = self.learning.registers(p)

        bus = self.bus

        m.submodules.control = ctl = ControlUnit(depth=p.depth, index_bits=ib)
        m.submodules.neuron_unit = nu = NeuronUnit(p, lfsr_reset=lfsr_seed(reset["LFSR"]))
        m.submodules.memory = mem = NeuronMemory(p)
        m.submodules.normaliser = norm = Normaliser(dims=n, width=p.width)

        # -------------------------------------------------------- registers
        autostart = Signal()
        irq_en = Signal()
        done = Signal()
        t_ini = Signal(p.tw, init=reset["T_INI"])
        t_min = Signal(p.tw, init=reset["T_MIN"])
        pr_min = Signal(PR_BITS, init=reset["PR_MIN"])
        alpha_shift = Signal(SHIFT_BITS, init=reset["ALPHA_SHIFT"])
        gamma_shift = Signal(SHIFT_BITS, init=reset["GAMMA_SHIFT"])
        eta_shift = Signal(SHIFT_BITS, init=reset["ETA_SHIFT"])
        prune_at = Signal(16, init=reset["PRUNE_AT"])
        cycles = Signal(ctl.cycle_bits)
        decodes = Signal(32)
        raw = [Signal(signed(RAW_BITS), name=f"raw{i}") for i in range(n)]
        offset = [Signal(signed(RAW_BITS), name=f"offset{i}") for i in range(n)]
        scale = [Signal(SCALE_BITS, init=1 << NORM_FRAC, name=f"scale{i}") for i in range(n)]
        table_index = Signal(ib)
        shadow = Signal(NeuronLayout(p))

        # -------------------------------------------------------- datapath wiring
        phase = ctl.phase
        m.d.comb += [
            nu.phase.eq(phase), nu.k.eq(ctl.k), nu.scan_end.eq(ctl.scan_end),
            ctl.create.eq(nu.create), ctl.updates.eq(nu.updates), ctl.rows.eq(nu.rows),
            nu.t_ini.eq(t_ini), nu.t_min.eq(t_min), nu.pr_min.eq(pr_min),
            nu.alpha_shift.eq(alpha_shift), nu.gamma_shift.eq(gamma_shift),
            nu.eta_shift.eq(eta_shift), nu.prune_at.eq(prune_at),
            self.busy.eq(ctl.busy),
            self.irq.eq(done & irq_en),
        ]
        for i in range(n):
            m.d.comb += [norm.raw[i].eq(raw[i]), norm.offset[i].eq(offset[i]),
                         norm.scale[i].eq(scale[i]), nu.s[i].eq(norm.s[i])]
            # The shared multipliers: the normaliser's in NORM, eq. (1)'s otherwise.
            a = Signal(signed(max(len(norm.mul_a[i]), len(nu.mul_a[i]))), name=f"mul{i}_a")
            b = Signal(signed(max(len(norm.mul_b[i]), len(nu.mul_b[i]))), name=f"mul{i}_b")
            prod = Signal(signed(len(a) + len(b)), name=f"mul{i}_p")
            with m.If(phase == Phase.NORM):
                m.d.comb += [a.eq(norm.mul_a[i]), b.eq(norm.mul_b[i])]
            with m.Else():
                m.d.comb += [a.eq(nu.mul_a[i]), b.eq(nu.mul_b[i])]
            m.d.comb += [prod.eq(a * b), norm.product[i].eq(prod), nu.product[i].eq(prod)]

        with m.If(nu.t_ini_we):
            m.d.sync += t_ini.eq(nu.t_ini_new)
        with m.If(phase == Phase.NORM):
            m.d.sync += done.eq(0)
        with m.If(ctl.finish):
            m.d.sync += [done.eq(1), cycles.eq(ctl.cycles), decodes.eq(decodes + 1)]

        # Memory ports: the neuron unit while busy, the bus's table access when idle.
        table_bank = table_index[:lb] if lb else C(0, 1)
        table_rd_idx = Signal(ib)  # neuron the table access reads this cycle
        m.d.comb += table_rd_idx.eq(table_index)
        table_wr = Signal()        # store the shadow at table_index this cycle
        # Port A: the neuron unit's reads, the table commit; port B: the neuron unit's
        # writes (it writes only while busy), the table load. The commit is stored in the
        # cycle after the request (the bus transaction is still running, so no decode can
        # start in between); a registered enable also keeps synthesis from merging the
        # two write ports into one, which would put a multiplexer back on the data.
        commit = Signal()
        commit_idx = Signal(ib)
        m.d.sync += commit.eq(table_wr)
        with m.If(table_wr):
            m.d.sync += commit_idx.eq(table_index)
        commit_bank = commit_idx[:lb] if lb else C(0, 1)
        m.d.comb += [nu.table_commit.eq(commit & shadow.valid), nu.table_row.eq(commit_idx >> lb)]
        for l in range(L):
            with m.If(ctl.busy):
                m.d.comb += [mem.rd_addr[l].eq(nu.rd_addr[l]), mem.wr_addr[l].eq(nu.wr_addr[l])]
            with m.Else():
                m.d.comb += [mem.rd_addr[l].eq(commit_idx >> lb),
                             mem.wr_addr[l].eq(table_rd_idx >> lb)]
            m.d.comb += [
                mem.wr_data[l].eq(nu.wr_data[l]), mem.wr_en[l].eq(nu.wr_en[l]),
                mem.a_wr_data[l].eq(shadow), mem.a_wr_en[l].eq(commit & (commit_bank == l)),
                nu.rd_data[l].eq(mem.rd_data[l]),
            ]

        # -------------------------------------------------------- register bus
        start = Signal()
        clear = Signal()
        m.d.comb += [ctl.start.eq(start | self.start), ctl.clear.eq(clear)]
        stage = Signal(2)          # 0: new request, 1: acknowledge, 2: loading the shadow
        rdata = Signal(32)
        err = Signal()
        m.d.comb += [bus.rdata.eq(rdata), bus.err.eq(err), bus.ack.eq(stage == 1)]
        word = bus.wdata
        addr = bus.addr
        act_words = p.active_words
        m.d.comb += nu.act_addr.eq(addr[2:])

        # Address decoding. The registers other than ACTIVE lie in the first 256 bytes
        # (64 words, selected by addr[2:8]); ACTIVE is the upper half of the window.
        fixed = [r for r in rm if not r.name.startswith("ACTIVE")]
        assert all(r.offset < _FIXED_BYTES for r in fixed) and OFF_ACTIVE >= _FIXED_BYTES
        widx = addr[2:8]
        low_ok = Signal()          # word aligned and inside the first 256 bytes
        m.d.comb += low_ok.eq((addr[:2] == 0) & (addr[8:] == 0))
        mapped = sum(1 << (r.offset >> 2) for r in fixed)
        writable = sum(1 << (r.offset >> 2) for r in fixed if r.access != "ro")
        in_active = Signal()
        m.d.comb += in_active.eq((addr[:2] == 0) & (addr[2:] >= (OFF_ACTIVE >> 2))
                                 & (addr[2:] < (OFF_ACTIVE >> 2) + act_words))
        rd_ok = Signal()
        wr_ok = Signal()
        m.d.comb += [
            rd_ok.eq((low_ok & C(mapped, 64).bit_select(widx, 1)) | in_active),
            wr_ok.eq(low_ok & C(writable, 64).bit_select(widx, 1)),
        ]

        def hit(name):
            """This request addresses register ``name`` (given ``low_ok``)."""
            return low_ok & (widx == (rm[name].offset >> 2))

        def read_value(name):
            """The word a read of register ``name`` returns."""
            r = rm[name]
            if name == "ID":
                return C(ID_VALUE, 32)
            if name == "CONFIG0":
                return C(r.pack(NEURONS=p.neurons, DIMS=p.dims, LANES=p.lanes), 32)
            if name == "CONFIG1":
                return C(r.pack(WIDTH=p.width, CENTRE_FRAC=p.centre_frac, T_BITS=p.tw), 32)
            if name == "CTRL":
                return _pack(r, AUTOSTART=autostart, IRQ_EN=irq_en)
            if name == "STATUS":
                return _pack(r, BUSY=ctl.busy, DONE=done, CREATED=nu.created, PRUNED=nu.pruned,
                             FULL=nu.full, USED=nu.used)
            if name == "RESULT":
                return _pack(r, COUNT=nu.count)
            if name == "EVENTS":
                return _pack(r, CREATED=Mux(nu.created, nu.created_idx, INDEX_NONE),
                             PRUNED=Mux(nu.pruned, nu.pruned_idx, INDEX_NONE))
            if name == "CYCLES":
                return cycles
            if name == "LFSR":
                return nu.lfsr
            if name == "T_INI":
                return t_ini
            if name == "T_MIN":
                return t_min
            if name == "PR_MIN":
                return pr_min
            if name == "RATES":
                return _pack(r, ALPHA_SHIFT=alpha_shift, GAMMA_SHIFT=gamma_shift,
                             ETA_SHIFT=eta_shift)
            if name == "PRUNE_AT":
                return prune_at
            if name == "DECODES":
                return decodes
            if name == "TABLE_INDEX":
                return table_index
            if name == "TABLE_CTRL":
                return C(0, 32)
            if name == "TABLE_VALID":
                return shadow.valid
            if name == "TABLE_T":
                return shadow.t
            if name == "TABLE_PR":
                return shadow.pr
            if name.startswith("TABLE_C"):
                return shadow.c[int(name[7:])]
            if name.startswith("INPUT"):
                kk = int(name[5:])
                hi = raw[2 * kk + 1].as_unsigned() if 2 * kk + 1 < n else C(0, 16)
                return Cat(raw[2 * kk].as_unsigned(), hi)
            if name.startswith("NORM_OFFSET"):
                return offset[int(name[11:])].as_unsigned()
            if name.startswith("NORM_SCALE"):
                return scale[int(name[10:])]
            raise AssertionError(name)

        def write_effects(name):
            """Statements that a write of ``bus.wdata`` to register ``name`` makes."""
            r = rm[name]
            f = lambda fname: word[r.field(fname).lsb:r.field(fname).lsb + r.field(fname).width]
            if name == "CTRL":
                return [autostart.eq(f("AUTOSTART")), irq_en.eq(f("IRQ_EN"))], \
                       [clear.eq(f("CLEAR")), start.eq(f("START") & ~f("CLEAR"))]
            if name == "LFSR":
                return [], [nu.seed_en.eq(1), nu.seed.eq(f("STATE"))]
            simple = {"T_INI": t_ini, "T_MIN": t_min, "PR_MIN": pr_min, "PRUNE_AT": prune_at}
            if name in simple:
                return [simple[name].eq(f("VALUE"))], []
            if name == "RATES":
                return [alpha_shift.eq(f("ALPHA_SHIFT")), gamma_shift.eq(f("GAMMA_SHIFT")),
                        eta_shift.eq(f("ETA_SHIFT"))], []
            if name == "TABLE_VALID":
                return [shadow.valid.eq(f("VALID"))], []
            if name == "TABLE_T":
                return [shadow.t.eq(f("VALUE"))], []
            if name == "TABLE_PR":
                return [shadow.pr.eq(f("VALUE"))], []
            if name.startswith("TABLE_C"):
                return [shadow.c[int(name[7:])].eq(f("VALUE"))], []
            if name.startswith("INPUT"):
                kk = int(name[5:])
                sync = [raw[2 * kk].eq(f("LO"))]
                if 2 * kk + 1 < n:
                    sync.append(raw[2 * kk + 1].eq(f("HI")))
                comb = [start.eq(autostart)] if kk == p.input_words - 1 else []
                return sync, comb
            if name.startswith("NORM_OFFSET"):
                return [offset[int(name[11:])].eq(f("VALUE"))], []
            if name.startswith("NORM_SCALE"):
                return [scale[int(name[10:])].eq(f("VALUE"))], []
            raise AssertionError(name)

        # The read data: a mux tree over the word index in which unmapped words are
        # don't-cares (an unmapped read returns 0 through the error path below).
        fixed_word = _mux_tree({r.offset >> 2: read_value(r.name) for r in fixed}, widx)
        kword = addr[2:11]         # ACTIVE word index (addr[11] is set in ACTIVE)
        act_lo = Mux((kword << 1) < nu.count, nu.act_lo, INDEX_NONE)
        act_hi = Mux((kword << 1) + 1 < nu.count, nu.act_hi, INDEX_NONE)
        active_word = Cat(act_lo.as_unsigned()[:16], act_hi.as_unsigned()[:16])
        rd_word = Signal(32)
        m.d.comb += rd_word.eq(Mux(addr[11], active_word, fixed_word))

        index_ok = Signal()        # a TABLE_INDEX write names a neuron
        m.d.comb += index_ok.eq(word[:16] < p.neurons)
        wr_err = Signal()
        m.d.comb += wr_err.eq(~wr_ok | ctl.busy | (bus.wstrb != 0b1111)
                              | (hit("TABLE_INDEX") & ~index_ok))

        with m.If(stage == 1):
            m.d.sync += [stage.eq(0), rdata.eq(0), err.eq(0)]
        with m.Elif(stage == 2):
            m.d.sync += [shadow.eq(Array(d.as_value() for d in mem.b_rd_data)[table_bank]),
                         stage.eq(1)]
        with m.Elif(bus.valid):
            m.d.sync += [stage.eq(1), err.eq(Mux(bus.write, wr_err, ~rd_ok))]
            with m.If(~bus.write & rd_ok):
                m.d.sync += rdata.eq(rd_word)
            with m.Elif(~wr_err):
                for r in fixed:
                    if r.access == "ro":
                        continue
                    with m.If(hit(r.name)):
                        if r.name == "TABLE_INDEX":
                            idx = word[:16]
                            m.d.comb += table_rd_idx.eq(idx)
                            m.d.sync += [table_index.eq(idx), stage.eq(2)]
                        elif r.name == "TABLE_CTRL":
                            commit = word[r.field("COMMIT").lsb]
                            nxt = word[r.field("NEXT").lsb]
                            m.d.comb += table_wr.eq(commit)
                            with m.If(nxt):
                                new_idx = Signal(ib, name="next_index")
                                m.d.comb += new_idx.eq(Mux(table_index == p.neurons - 1, 0,
                                                           table_index + 1))
                                m.d.sync += [table_index.eq(new_idx), stage.eq(2)]
                                m.d.comb += table_rd_idx.eq(new_idx)
                        else:
                            sync, comb = write_effects(r.name)
                            m.d.sync += sync
                            m.d.comb += comb
        return m


#: Bytes at the start of a window that hold every register but ACTIVE.
_FIXED_BYTES = 0x100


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
    return Cat(*parts)
