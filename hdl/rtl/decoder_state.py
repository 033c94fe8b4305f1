"""Decoder state: everything of one ARM decoder that outlives a decode.

The register file and its bus side (every register of ``docs/arm-decoder.md``,
section 8), the neuron memory, the LFSR (:class:`~.pruning.Pruning`), T_INI, DECODES,
the high-water mark H, the results (STATUS, RESULT, EVENTS, CYCLES) and the ACTIVE
list. A decode is run by a :class:`~.decode_engine.DecodeEngine` through the
decoder's ``engine`` port: one engine of its own (:class:`~.decoder.DecoderCore`), or
one engine that several decoders share (:class:`~.engine_selector.EngineSelector`).

Sharing (``shared=True``): the decoder asks for the engine (``req_start``,
``req_clear``) and waits, BUSY, until ``grant``; ``sel`` (registered) says the engine is
its own, and the decoder applies the engine's strobes only then. Every value it
hands to the engine is zero while ``sel`` is low, so that the selector ORs the
decoders' values instead of multiplexing them: the neuron memory's read data by the
block RAM's output reset, the registers and the pruning decision by AND gates
(synthesis folds them into the OR: a one-hot AND-OR). Copies of the registers taken at
``grant`` instead of the gates were measured and cost more (5,677 against 5,573 LUTs
for INPUT alone; 5,573 against 5,067 for all).
"""

from amaranth import *
from amaranth.lib import wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In, Out

from ..contract.lfsr import lfsr_seed
from ..contract.params import (INDEX_NONE, NORM_FRAC, PR_BITS, RAW_BITS, SCALE_BITS,
                              SHIFT_BITS, DecoderParams, LearningParams)
from ..contract.regmap import ID_VALUE, OFF_ACTIVE, WINDOW_BYTES, register_map
from .bus import RegisterBusSignature
from .decode_engine import EngineSignature, cycle_bits
from .memory import NeuronLayout, NeuronMemory
from .pruning import Pruning

__all__ = ["DecoderState", "ADDR_WIDTH", "check_params", "core_members"]

#: Byte-address bits of one decoder's window.
ADDR_WIDTH = (WINDOW_BYTES - 1).bit_length()


def check_params(params, learning):
    """``(params, learning)`` with their defaults, or TypeError."""
    if params is None:
        params = DecoderParams()
    if not isinstance(params, DecoderParams):
        raise TypeError(f"params must be a DecoderParams, not {params!r}")
    if learning is not None and not isinstance(learning, LearningParams):
        raise TypeError(f"learning must be a LearningParams, not {learning!r}")
    return params, learning or LearningParams()


def core_members():
    """A decoder's ports towards the CPU's side: the internal register bus, START (the
    coprocessor's START register), irq and busy. :class:`~.decoder.DecoderCore` has
    these; :class:`DecoderState` has them and its side of the decode engine."""
    return {
        "bus": In(RegisterBusSignature(ADDR_WIDTH)),
        "start": In(1),
        "irq": Out(1),
        "busy": Out(1),
    }


class DecoderState(wiring.Component):
    """One ARM decoder's registers, memory and results, behind the internal register bus.

    A request is acknowledged one cycle after it is seen (three for a table load), as
    in ``docs/arm-decoder.md``, "Timing". ``bus.rdata`` and ``bus.err`` are zero
    except in the acknowledge cycle, so that a coprocessor can OR several decoders'.

    Parameters
    ----------
    params : DecoderParams
    learning : LearningParams, optional
    shared : bool
        The engine serves other decoders too (see the module's docstring).
    collision_probe : Signal(1), optional
        Formal harnesses only (:class:`~.memory.NeuronMemory`).

    Attributes
    ----------
    bus : In(RegisterBusSignature(12))
    start : In(1)
        Start a decode, as CTRL.START does (ignored while busy); the coprocessor's
        START register drives it. Not while a request of ``bus`` is in progress (the
        coprocessor's one bus guarantees that: START is a request of its own).
    irq : Out(1)
    busy : Out(1)
        STATUS.BUSY: a decode or a clear asked for and not finished.
    engine : In(EngineSignature(params))
    req_start, req_clear : Out(1)
        The decoder asks for the engine, for a decode or a clear (registered: from the
        cycle after the bus's request or START until the engine takes it).
    grant : In(1)
        The engine takes this decoder's request in this cycle (``shared`` only).
    sel : In(1)
        The engine is this decoder's (registered; ``shared`` only).
    """

    def __init__(self, params=None, *, learning=None, shared=False, collision_probe=None):
        self.params, self.learning = check_params(params, learning)
        if not isinstance(shared, bool):
            raise TypeError(f"shared must be True or False, not {shared!r}")
        self.shared = shared
        self.collision_probe = collision_probe
        self.regmap = register_map(self.params)
        super().__init__({
            **core_members(),
            "engine": In(EngineSignature(self.params)),
            "req_start": Out(1),
            "req_clear": Out(1),
            "grant": In(1),
            "sel": In(1, init=1),
        })

    def elaborate(self, platform):
        m = Module()
        p = self.params
        rm = self.regmap
        n, L, ib = p.dims, p.lanes, p.index_bits
        lb = p.lane_bits
        reset = self.learning.registers(p)
        shared = self.shared

        bus = self.bus
        eng = self.engine

        m.submodules.memory = mem = NeuronMemory(p, read_gate=shared,
                                                 collision_probe=self.collision_probe)
        m.submodules.pruning = pruning = Pruning(reset=lfsr_seed(reset["LFSR"]))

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
        cycles = Signal(cycle_bits(p))
        decodes = Signal(32)
        raw = [Signal(signed(RAW_BITS), name=f"raw{i}") for i in range(n)]
        offset = [Signal(signed(RAW_BITS), name=f"offset{i}") for i in range(n)]
        scale = [Signal(SCALE_BITS, init=1 << NORM_FRAC, name=f"scale{i}") for i in range(n)]
        table_index = Signal(ib)
        shadow = Signal(NeuronLayout(p))
        rows = Signal(range(p.depth + 1))     # ceil(H/L)
        # results of the last decode
        count = Signal(ib + 1)
        created = Signal()
        created_idx = Signal(ib)
        pruned = Signal()
        pruned_idx = Signal(ib)
        full = Signal()
        used = Signal(ib + 1)

        # -------------------------------------------------------- the engine
        start = Signal()           # CTRL.START or AUTOSTART, from the bus
        clear = Signal()           # CTRL.CLEAR, from the bus
        # The bus's START and CLEAR are registered first (BUSY from the write's
        # acknowledge on, as before), so that the request logic below starts from
        # registers: the write's decoding stays off DONE's and the requests' enables.
        bus_start = Signal()
        bus_clear = Signal()
        m.d.sync += [bus_start.eq(start), bus_clear.eq(clear)]
        want_start = Signal()
        m.d.comb += want_start.eq(bus_start | self.start)
        # A request is registered before it goes to the engine (the bus's decoding stays
        # off the engine's control), and (shared) waits there until the engine takes it
        # (lowest decoder first). BUSY rises with it.
        pend_start = Signal()
        pend_clear = Signal()
        engaged = Signal()         # a request waits, or the engine works for this decoder
        new_req = Signal()
        m.d.comb += new_req.eq((want_start | bus_clear) & ~engaged)
        m.d.comb += [self.req_start.eq(pend_start), self.req_clear.eq(pend_clear)]
        # a decoder of its own has the engine at once
        taken = self.grant if shared else pend_start | pend_clear
        with m.If(taken):
            m.d.sync += [pend_start.eq(0), pend_clear.eq(0)]
        with m.Elif(new_req):
            m.d.sync += [pend_start.eq(~bus_clear), pend_clear.eq(bus_clear)]
            # A waiting decode is a decode in progress: DONE falls now.
            with m.If(~bus_clear):
                m.d.sync += done.eq(0)
        # The engine works for this decoder: (sel if shared else 1) & eng.busy, kept in
        # a register of its own from the events that change it (the engine starts the
        # cycle after it takes the request, and is idle after ``ends``), so that BUSY
        # and the write refusal start from registers here, not from the selector's
        # ``sel``, which fans out to every value this decoder hands the engine. After
        # reset the engine clears every decoder's memory.
        mine = Signal(init=1)
        with m.If(taken):
            m.d.sync += mine.eq(1)
        with m.Elif(eng.ends):
            m.d.sync += mine.eq(0)
        m.d.comb += [engaged.eq(pend_start | pend_clear | mine),
                     self.busy.eq(engaged | bus_start | bus_clear)]

        def to_engine(port, value):
            """Hand ``value`` to the engine: as it is, or (shared) zero unless ``sel``
            (the selector ORs the decoders' values; one-hot AND-OR, no mux tree)."""
            m.d.comb += port.eq(Mux(self.sel, value, 0) if shared else value)

        for i in range(n):
            to_engine(eng.raw[i], raw[i])
            to_engine(eng.offset[i], offset[i])
            to_engine(eng.scale[i], scale[i])
        for port, value in ((eng.t_ini, t_ini), (eng.t_min, t_min), (eng.pr_min, pr_min),
                            (eng.alpha_shift, alpha_shift), (eng.gamma_shift, gamma_shift),
                            (eng.eta_shift, eta_shift), (eng.prune_at, prune_at),
                            (eng.rows, rows), (eng.prune, pruning.prune)):
            to_engine(port, value)
        m.d.comb += [
            pruning.step.eq(eng.prune_step & mine),
            pruning.candidate_pr.eq(eng.cand_pr),
            self.irq.eq(done & irq_en),
        ]

        with m.If(eng.t_ini_we & mine):
            m.d.sync += t_ini.eq(eng.t_ini_new)
        with m.If(eng.norm & mine):
            m.d.sync += [done.eq(0), created.eq(0), pruned.eq(0), full.eq(0)]
        with m.If(eng.decide & mine):
            m.d.sync += [used.eq(eng.res_used), full.eq(eng.res_full),
                         pruned_idx.eq(eng.res_pruned_idx)]
            with m.If(eng.create):
                m.d.sync += [created.eq(1), created_idx.eq(eng.res_created_idx)]
        with m.If(eng.set_pruned & mine):
            m.d.sync += pruned.eq(1)
        with m.If(mine):
            m.d.sync += count.eq(eng.count_next)
        with m.If(eng.finish & mine):
            m.d.sync += [done.eq(1), cycles.eq(eng.cycles), decodes.eq(decodes + 1)]

        # The active list: two single-port LUT RAMs (one address each, the engine's
        # while it works for this decoder, the bus's otherwise: ACTIVE is defined only
        # once DONE; a register, ``mine``, selects).
        act_addr = Signal(max(1, (p.active_words - 1).bit_length()))
        outs = []
        for h in range(2):
            om = Memory(shape=unsigned(ib), depth=max(2, p.active_words), init=[])
            m.submodules[f"active{h}"] = om
            outs.append((om.write_port(), om.read_port(domain="comb")))
        out_addr = Signal.like(act_addr)
        m.d.comb += out_addr.eq(Mux(mine, eng.out_count >> 1, act_addr))
        for h in range(2):
            wp, rp = outs[h]
            m.d.comb += [rp.addr.eq(out_addr), wp.addr.eq(out_addr),
                         wp.data.eq(eng.append_idx),
                         wp.en.eq(eng.append & mine & (eng.out_count[0] == h))]
        act_lo, act_hi = outs[0][1].data, outs[1][1].data

        # Memory ports: the engine's while it works for this decoder, the bus's table
        # access otherwise (a table load reads TABLE_INDEX's neuron in the cycle after
        # the request, from the register: the bus's data stays off the address).
        table_bank = table_index[:lb] if lb else C(0, 1)
        table_wr = Signal()        # store the shadow at table_index this cycle
        # Port A: the engine's reads, the table commit; port B: the engine's writes (it
        # writes only while busy), the table load. The commit is stored in the cycle
        # after the request (the bus transaction is still running, so no decode can
        # start in between); a registered enable also keeps synthesis from merging the
        # two write ports into one, which would put a multiplexer back on the data.
        commit = Signal()
        commit_idx = Signal(ib)
        m.d.sync += commit.eq(table_wr)
        with m.If(table_wr):
            m.d.sync += commit_idx.eq(table_index)
        commit_bank = commit_idx[:lb] if lb else C(0, 1)
        table_row = commit_idx >> lb
        if shared:
            m.d.comb += mem.rd_gate.eq(self.sel)
        for l in range(L):
            with m.If(mine):
                m.d.comb += [mem.rd_addr[l].eq(eng.rd_addr[l]), mem.wr_addr[l].eq(eng.wr_addr[l])]
            with m.Else():
                m.d.comb += [mem.rd_addr[l].eq(commit_idx >> lb),
                             mem.wr_addr[l].eq(table_index >> lb)]
            m.d.comb += [
                mem.wr_data[l].eq(eng.wr_data[l]), mem.wr_en[l].eq(eng.wr_en[l] & mine),
                mem.a_wr_data[l].eq(shadow), mem.a_wr_en[l].eq(commit & (commit_bank == l)),
                eng.rd_data[l].eq(mem.rd_data[l]),
            ]

        # H rises with a created neuron and with a valid word stored by the bus; nothing
        # lowers it but CLEAR (a pruned neuron leaves a hole).
        with m.If(eng.clearing & mine):
            m.d.sync += rows.eq(0)
        with m.Elif(eng.rows_we & mine):
            m.d.sync += rows.eq(eng.rows_new)
        with m.Elif(commit & shadow.valid & (table_row >= rows)):
            m.d.sync += rows.eq(table_row + 1)

        # -------------------------------------------------------- register bus
        # 0: new request, 1: acknowledge, 2: reading the table, 3: loading the shadow
        stage = Signal(2)
        rdata = Signal(32)
        err = Signal()
        m.d.comb += [bus.rdata.eq(rdata), bus.err.eq(err), bus.ack.eq(stage == 1)]
        word = bus.wdata
        addr = bus.addr
        act_words = p.active_words
        m.d.comb += act_addr.eq(addr[2:])

        # Address decoding. The registers other than ACTIVE lie in the first 256 bytes
        # (64 words, selected by addr[2:8]); ACTIVE is the upper half of the window.
        fixed = [r for r in rm if r.kind != "ACTIVE"]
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

        # One table by register kind (an array's elements share a kind and differ in
        # their index, regmap.Register): what a read returns, and the (sync, comb)
        # statements a write of ``bus.wdata`` makes. The bus logic below walks the map
        # by offset and takes each register's entries from here.
        def f(r, fname):
            fld = r.field(fname)
            return word[fld.lsb:fld.lsb + fld.width]

        def input_word(k):
            hi = raw[2 * k + 1].as_unsigned() if 2 * k + 1 < n else C(0, 16)
            return Cat(raw[2 * k].as_unsigned(), hi)

        def input_write(r, k):
            sync = [raw[2 * k].eq(f(r, "LO"))]
            if 2 * k + 1 < n:
                sync.append(raw[2 * k + 1].eq(f(r, "HI")))
            comb = [start.eq(autostart)] if k == p.input_words - 1 else []
            return sync, comb

        readers = {
            "ID": lambda r, k: C(ID_VALUE, 32),
            "CONFIG0": lambda r, k: C(r.pack(NEURONS=p.neurons, DIMS=p.dims, LANES=p.lanes), 32),
            "CONFIG1": lambda r, k: C(r.pack(WIDTH=p.width, CENTRE_FRAC=p.centre_frac,
                                             T_BITS=p.tw), 32),
            "CTRL": lambda r, k: _pack(r, AUTOSTART=autostart, IRQ_EN=irq_en),
            "STATUS": lambda r, k: _pack(r, BUSY=self.busy, DONE=done, CREATED=created,
                                         PRUNED=pruned, FULL=full, USED=used),
            "RESULT": lambda r, k: _pack(r, COUNT=count),
            "EVENTS": lambda r, k: _pack(r, CREATED=Mux(created, created_idx, INDEX_NONE),
                                         PRUNED=Mux(pruned, pruned_idx, INDEX_NONE)),
            "CYCLES": lambda r, k: cycles,
            "LFSR": lambda r, k: pruning.state,
            "T_INI": lambda r, k: t_ini,
            "T_MIN": lambda r, k: t_min,
            "PR_MIN": lambda r, k: pr_min,
            "RATES": lambda r, k: _pack(r, ALPHA_SHIFT=alpha_shift, GAMMA_SHIFT=gamma_shift,
                                        ETA_SHIFT=eta_shift),
            "PRUNE_AT": lambda r, k: prune_at,
            "DECODES": lambda r, k: decodes,
            "TABLE_INDEX": lambda r, k: table_index,
            "TABLE_CTRL": lambda r, k: C(0, 32),
            "TABLE_VALID": lambda r, k: shadow.valid,
            "TABLE_T": lambda r, k: shadow.t,
            "TABLE_PR": lambda r, k: shadow.pr,
            "TABLE_C": lambda r, k: shadow.c[k],
            "INPUT": lambda r, k: input_word(k),
            "NORM_OFFSET": lambda r, k: offset[k].as_unsigned(),
            "NORM_SCALE": lambda r, k: scale[k],
        }
        # TABLE_INDEX and TABLE_CTRL start a table read; the bus logic does them.
        writers = {
            "CTRL": lambda r, k: ([autostart.eq(f(r, "AUTOSTART")), irq_en.eq(f(r, "IRQ_EN"))],
                                  [clear.eq(f(r, "CLEAR")),
                                   start.eq(f(r, "START") & ~f(r, "CLEAR"))]),
            "LFSR": lambda r, k: ([], [pruning.seed_en.eq(1), pruning.seed.eq(f(r, "STATE"))]),
            "T_INI": lambda r, k: ([t_ini.eq(f(r, "VALUE"))], []),
            "T_MIN": lambda r, k: ([t_min.eq(f(r, "VALUE"))], []),
            "PR_MIN": lambda r, k: ([pr_min.eq(f(r, "VALUE"))], []),
            "PRUNE_AT": lambda r, k: ([prune_at.eq(f(r, "VALUE"))], []),
            "RATES": lambda r, k: ([alpha_shift.eq(f(r, "ALPHA_SHIFT")),
                                    gamma_shift.eq(f(r, "GAMMA_SHIFT")),
                                    eta_shift.eq(f(r, "ETA_SHIFT"))], []),
            "TABLE_VALID": lambda r, k: ([shadow.valid.eq(f(r, "VALID"))], []),
            "TABLE_T": lambda r, k: ([shadow.t.eq(f(r, "VALUE"))], []),
            "TABLE_PR": lambda r, k: ([shadow.pr.eq(f(r, "VALUE"))], []),
            "TABLE_C": lambda r, k: ([shadow.c[k].eq(f(r, "VALUE"))], []),
            "INPUT": input_write,
            "NORM_OFFSET": lambda r, k: ([offset[k].eq(f(r, "VALUE"))], []),
            "NORM_SCALE": lambda r, k: ([scale[k].eq(f(r, "VALUE"))], []),
        }

        def read_value(r):
            """The word a read of register ``r`` returns."""
            return readers[r.kind](r, r.index)

        def write_effects(r):
            """Statements that a write of ``bus.wdata`` to register ``r`` makes."""
            return writers[r.kind](r, r.index)

        # The read data: a mux tree over the word index in which unmapped words are
        # don't-cares (an unmapped read returns 0 through the error path below).
        fixed_word = _mux_tree({r.offset >> 2: read_value(r) for r in fixed}, widx)
        kword = addr[2:11]         # ACTIVE word index (addr[11] is set in ACTIVE)
        act_lo = Mux((kword << 1) < count, act_lo, INDEX_NONE)
        act_hi = Mux((kword << 1) + 1 < count, act_hi, INDEX_NONE)
        active_word = Cat(act_lo.as_unsigned()[:16], act_hi.as_unsigned()[:16])
        rd_word = Signal(32)
        m.d.comb += rd_word.eq(Mux(addr[11], active_word, fixed_word))

        # A write is refused as a whole (unmapped, read-only, busy, partial strobes) or,
        # for TABLE_INDEX alone, by its data. A register's write enable needs only what
        # its own address hit does not imply: BUSY and the strobes (a hit on a writable
        # register is a mapped, writable word), and, for TABLE_INDEX, the data's range
        # check. The address map's bit select and the data's carry chain stay in ``err``,
        # off the clock enables of hundreds of flip-flops (the ECP5's critical path,
        # docs/fpga.md section 9).
        index_ok = Signal()        # a TABLE_INDEX write names a neuron
        m.d.comb += index_ok.eq(word[:16] < p.neurons)
        may_write = Signal()       # a write to a writable register would be carried out
        m.d.comb += may_write.eq(bus.write & ~self.busy & (bus.wstrb == 0b1111))
        wr_err = Signal()          # (used for writes only)
        m.d.comb += wr_err.eq(~(wr_ok & may_write) | (hit("TABLE_INDEX") & ~index_ok))

        with m.If(stage == 1):
            m.d.sync += [stage.eq(0), rdata.eq(0), err.eq(0)]
        with m.Elif(stage == 2):
            m.d.sync += stage.eq(3)
        with m.Elif(stage == 3):
            m.d.sync += [shadow.eq(Array(d.as_value() for d in mem.b_rd_data)[table_bank]),
                         stage.eq(1)]
        with m.Elif(bus.valid):
            m.d.sync += [stage.eq(1), err.eq(Mux(bus.write, wr_err, ~rd_ok))]
            with m.If(~bus.write & rd_ok):
                m.d.sync += rdata.eq(rd_word)
            # not an Elif: a write's enables would then wait for the read's address check
            with m.If(may_write):
                for r in fixed:
                    if r.access == "ro":
                        continue
                    with m.If(hit(r.name)):
                        if r.kind == "TABLE_INDEX":
                            with m.If(index_ok):
                                m.d.sync += [table_index.eq(word[:16]), stage.eq(2)]
                        elif r.kind == "TABLE_CTRL":
                            commit = word[r.field("COMMIT").lsb]
                            nxt = word[r.field("NEXT").lsb]
                            m.d.comb += table_wr.eq(commit)
                            with m.If(nxt):
                                new_idx = Signal(ib, name="next_index")
                                m.d.comb += new_idx.eq(Mux(table_index == p.neurons - 1, 0,
                                                           table_index + 1))
                                m.d.sync += [table_index.eq(new_idx), stage.eq(2)]
                        else:
                            sync, comb = write_effects(r)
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
