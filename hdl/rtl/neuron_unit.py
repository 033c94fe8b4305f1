"""Neuron unit (Fig. 4): the lanes that scan the memory, the trackers, and the update
pass that applies eqs. (1), (2) and step 5 to the active neurons.

It holds only what one decode needs (the trackers, the per-bank lists of active
neurons, the update walk): what outlives a decode (the high-water mark H, the LFSR,
the results and the ACTIVE list) is the decoder's state
(:class:`~.decoder_state.DecoderState`), which the unit reads as inputs and updates
through the strobes below, so that one unit can serve several decoders in turn
(:class:`~.decode_engine.DecodeEngine`).

SCAN is a pipeline across the ``L`` banks (the read, |S - C|, the sum, the compare
with T, the trackers: ``SCAN_LATENCY`` cycles from a word's read to its tracking) over
the first R words of each bank, R = ceil(H/L) for the high-water mark H (every neuron
from H on is unused, so the scan stops there); the trackers keep per-bank lists of the
active neurons, the lowest unused index (neuron H when the scanned words have no hole),
the nearest neuron and the pruning candidate. UPDATE walks the lists bank by bank,
one neuron a cycle, and writes each back ``UPDATE_LATENCY`` cycles after the walk
finds it (the walk's register, the read, the word's lane, S - C and the T and Pr
differences, the product and their shifts, the rate shift and the subtractions,
C + step): the neurons of one update are all different, so no write is ever read
back inside the pipeline.
"""

from amaranth import *
from amaranth.lib import wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In, Out

from ..contract.params import (PR_BITS, PR_ONE, READ_LATENCY, SCAN_LATENCY, SHIFT_BITS,
                              UPDATE_LATENCY, DecoderParams)
from .centre_update import CentreUpdate
from .control import Phase, counter_bits
from .distance import ManhattanDistance
from .memory import NeuronLayout
from .threshold_update import ThresholdUpdate, delay

__all__ = ["NeuronUnit", "learning_members", "memory_members", "decision_members",
           "shared_members"]


def _first(m, bits, name):
    """Index of the lowest set bit of ``bits`` (a list of 1-bit values) and 'any'."""
    idx = Signal(range(max(2, len(bits))), name=f"{name}_idx")
    anyb = Signal(name=f"{name}_any")
    for i in reversed(range(len(bits))):
        with m.If(bits[i]):
            m.d.comb += idx.eq(i)
    m.d.comb += anyb.eq(Cat(*bits).any())
    return idx, anyb


def _pick(values, index):
    """``values[index]``; with one value, that value (an index signal is at least one
    bit wide, and an Array indexed out of range would cost a gate per bit)."""
    return values[0] if len(values) == 1 else Array(values)[index]


def _argmin(m, keys, enables, name):
    """(key, lane, any) of the smallest enabled key, lowest lane on a tie: a tree."""
    items = [(keys[i], C(i, range(max(2, len(keys)))), enables[i]) for i in range(len(keys))]
    level = 0
    while len(items) > 1:
        nxt = []
        for a in range(0, len(items), 2):
            if a + 1 == len(items):
                nxt.append(items[a])
                continue
            (ka, ia, ea), (kb, ib, eb) = items[a], items[a + 1]
            take_b = Signal(name=f"{name}_l{level}_{a}")
            m.d.comb += take_b.eq(eb & (~ea | (kb < ka)))
            k = Signal.like(ka, name=f"{name}_l{level}_{a}_k")
            i = Signal.like(ia, name=f"{name}_l{level}_{a}_i")
            e = Signal(name=f"{name}_l{level}_{a}_e")
            m.d.comb += [k.eq(Mux(take_b, kb, ka)), i.eq(Mux(take_b, ib, ia)), e.eq(ea | eb)]
            nxt.append((k, i, e))
        items = nxt
        level += 1
    return items[0]


def learning_members(params):
    """The decoder's learning registers, which the neuron unit reads (``In``)."""
    p = params
    return {
        "t_ini": In(unsigned(p.tw)),
        "t_min": In(unsigned(p.tw)),
        "pr_min": In(unsigned(PR_BITS)),
        "alpha_shift": In(SHIFT_BITS),
        "gamma_shift": In(SHIFT_BITS),
        "eta_shift": In(SHIFT_BITS),
        "prune_at": In(16),
    }


def memory_members(params):
    """The neuron unit's side of the neuron memory, one of each per bank: port A's
    address and read data, port B's address, write word and enable."""
    p = params
    aw = max(1, (p.depth - 1).bit_length())
    layout = NeuronLayout(p)
    return {
        "rd_addr": Out(aw).array(p.lanes),
        "rd_data": In(layout).array(p.lanes),
        "wr_addr": Out(aw).array(p.lanes),
        "wr_data": Out(layout).array(p.lanes),
        "wr_en": Out(1).array(p.lanes),
    }


def decision_members(params):
    """What a decode decides and the decoder stores: H, eq. (3), the pruning
    handshake and the results (valid in DECIDE unless said), and the active list."""
    p = params
    ib = p.index_bits
    return {
        # words per bank that SCAN reads, ceil(H/L) (the decoder's H); in DECIDE,
        # rows_new is stored when rows_we (a create past the scanned words)
        "rows": In(range(p.depth + 1)),
        "rows_we": Out(1),
        "rows_new": Out(range(p.depth + 1)),
        "create": Out(1),
        # T_ini after eq. (3), to be stored when t_ini_we
        "t_ini_new": Out(unsigned(p.tw)),
        "t_ini_we": Out(1),
        # the decoder's pruning unit: in DECIDE, step its LFSR (prune_step) and
        # prune = rnd() > cand_pr
        "prune_step": Out(1),
        "cand_pr": Out(PR_BITS),
        "prune": In(1),
        # results, to the decoder's registers: used (zero outside DECIDE), full,
        # pruned_idx and (when create) created_idx; set_pruned: the pruned neuron is
        # written
        "res_used": Out(ib + 1),
        "res_full": Out(1),
        "res_pruned_idx": Out(ib),
        "res_created_idx": Out(ib),
        "set_pruned": Out(1),
        # the active list: append append_idx at entry out_count (two per ACTIVE
        # word); count_next is the count after this cycle
        "append": Out(1),
        "append_idx": Out(ib),
        "out_count": Out(ib + 1),
        "count_next": Out(ib + 1),
    }


def shared_members(params):
    """The members that the neuron unit and the decode engine's port share: the engine
    passes them through between the unit and the decoder it serves."""
    return {**learning_members(params), **memory_members(params),
            **decision_members(params)}


class NeuronUnit(wiring.Component):
    """Datapath of one ARM decoder.

    Parameters
    ----------
    params : DecoderParams
    """

    def __init__(self, params):
        if not isinstance(params, DecoderParams):
            raise TypeError(f"params must be a DecoderParams, not {params!r}")
        self.params = p = params
        kw = counter_bits(p.depth, p.index_bits)
        ib = p.index_bits
        super().__init__({
            # from the control unit
            "phase": In(3),
            "k": In(kw),
            "scan_end": In(1),
            # the normalised inputs
            "s": In(unsigned(p.width)).array(p.dims),
            # shared multipliers
            "mul_a": Out(signed(p.cw + 1)).array(p.dims),
            "mul_b": Out(signed(p.tw + 1)).array(p.dims),
            "product": In(signed(p.cw + p.tw + 2)).array(p.dims),
            # to the control unit (valid in DECIDE), beside decision_members' create
            "updates": Out(ib + 1),
            **shared_members(p),
        })

    def elaborate(self, platform):
        m = Module()
        p = self.params
        L, D, n, fc = p.lanes, p.depth, p.dims, p.centre_frac
        ib = p.index_bits
        aw = len(self.rd_addr[0])
        lb = p.lane_bits
        phase, k = self.phase, self.k

        def index(addr, lane):
            """Neuron index j = addr * L + lane."""
            return addr[:ib] if lb == 0 else Cat(lane[:lb], addr)[:ib]

        # S with the centre's fraction bits, from the normaliser in SCAN's first cycle
        # (the product of NORM's operands comes out then).
        s_c = [Signal(p.cw, name=f"s_c{i}") for i in range(n)]
        with m.If((phase == Phase.SCAN) & (k == 0)):
            m.d.sync += [s_c[i].eq(self.s[i] << fc) for i in range(n)]

        # ---------------------------------------------------------------- SCAN
        # SCAN cycle k reads word k of every bank (k < R); the word is tracked in cycle
        # k + SCAN_LATENCY: its data comes READ_LATENCY cycles after the read, the
        # distance two cycles later, the compare with T in the next.
        rows = self.rows
        scan_rd = Signal(aw)
        m.d.comb += scan_rd.eq(k)
        s0_en = Signal()
        m.d.comb += s0_en.eq((phase == Phase.SCAN) & (k < rows))
        s2_en = delay(m, s0_en, SCAN_LATENCY, "scan_en")
        s2_addr = delay(m, scan_rd, SCAN_LATENCY, "scan_addr")
        s2_act = [Signal(name=f"s2_act{l}") for l in range(L)]
        s2_vld = [Signal(name=f"s2_vld{l}") for l in range(L)]
        s2_d = [Signal(p.tw, name=f"s2_d{l}") for l in range(L)]
        s2_pr = [Signal(PR_BITS, name=f"s2_pr{l}") for l in range(L)]
        for l in range(L):
            dist = ManhattanDistance(dims=n, cw=p.cw)
            m.submodules[f"distance{l}"] = dist
            m.d.comb += [dist.s[i].eq(s_c[i]) for i in range(n)]
            m.d.comb += [dist.c[i].eq(self.rd_data[l].c[i]) for i in range(n)]
            # the word beside its distance
            word = delay(m, self.rd_data[l], dist.latency, f"scan_word{l}")
            m.d.sync += [
                s2_vld[l].eq(word.valid),
                s2_act[l].eq(word.valid & (dist.d < word.t)),
                s2_d[l].eq(dist.d),
                s2_pr[l].eq(word.pr),
            ]

        # Trackers, reset in NORM, updated by the last stage.
        cnt = [Signal(range(D + 1), name=f"cnt{l}") for l in range(L)]
        lists = []
        # One address per list, a register: the position lpos, which SCAN steps with the
        # count (both from 0, one per active neuron tracked: it writes at the count) and
        # DECIDE and UPDATE walk; so each list maps to single-port LUT RAM with nothing
        # in front of its address.
        lpos = [Signal(range(D + 1), name=f"list{l}_pos") for l in range(L)]
        for l in range(L):
            lst = Memory(shape=unsigned(aw), depth=D, init=[])
            m.submodules[f"list{l}"] = lst
            lists.append((lst.write_port(), lst.read_port(domain="comb")))
            m.d.comb += [lists[l][0].addr.eq(lpos[l]), lists[l][1].addr.eq(lpos[l])]
        used = Signal(ib + 1)
        # free_*: the neuron a create takes, set up in NORM as the first one past the
        # scanned words (word R of bank 0) if the memory has it, replaced by the first
        # hole that the scan finds (hole: found one).
        free_found = Signal()
        free_idx = Signal(ib)
        hole = Signal()
        near_found = Signal()
        near_d = Signal(p.tw)
        near_idx = Signal(ib)
        cand_found = Signal()
        cand_pr = Signal(PR_BITS)
        cand_idx = Signal(ib)

        free_lane, any_free = _first(m, [~v for v in s2_vld], "free")
        near_key, near_lane, any_vld = _argmin(m, s2_d, s2_vld, "near")
        cand_key, cand_lane, any_act = _argmin(m, s2_pr, s2_act, "cand")
        popcount = sum(s2_vld[1:], s2_vld[0].as_unsigned())

        with m.If(phase == Phase.NORM):
            m.d.sync += [c.eq(0) for c in cnt] + [q.eq(0) for q in lpos]
            m.d.sync += [used.eq(0), near_found.eq(0), cand_found.eq(0), hole.eq(0),
                         free_found.eq(rows != D), free_idx.eq(rows << lb)]
        with m.Elif((phase == Phase.SCAN) & s2_en):
            for l in range(L):
                wp = lists[l][0]
                m.d.comb += [wp.data.eq(s2_addr), wp.en.eq(s2_act[l])]
                m.d.sync += [cnt[l].eq(cnt[l] + s2_act[l]), lpos[l].eq(lpos[l] + s2_act[l])]
            m.d.sync += used.eq(used + popcount)
            with m.If(any_free & ~hole):
                m.d.sync += [hole.eq(1), free_found.eq(1), free_idx.eq(index(s2_addr, free_lane))]
            with m.If(any_vld & (~near_found | (near_key < near_d))):
                m.d.sync += [near_found.eq(1), near_d.eq(near_key),
                             near_idx.eq(index(s2_addr, near_lane))]
            with m.If(any_act & (~cand_found | (cand_key < cand_pr))):
                m.d.sync += [cand_found.eq(1), cand_pr.eq(cand_key),
                             cand_idx.eq(index(s2_addr, cand_lane))]

        # ---------------------------------------------------------------- DECIDE
        total = Signal(ib + 1)
        m.d.comb += total.eq(sum(cnt[1:], cnt[0]))
        create = Signal()
        absorb = Signal()
        updates = self.updates
        # "None active" is ~cand_found (a register: the scan found an active neuron),
        # not total == 0, which would put the lanes' count sum in front of the create's
        # write enable and the walk's first item.
        m.d.comb += [
            create.eq(~cand_found & free_found),
            absorb.eq(~cand_found & ~free_found),
            self.create.eq(create),
            updates.eq(Mux(absorb, 1, total)),
        ]
        # used >= PRUNE_AT, registered with each change of used (in NORM and with each
        # tracked word), so that in DECIDE the compare is not in front of the LFSR
        used_next = Signal.like(used)
        m.d.comb += used_next.eq(Mux(phase == Phase.NORM, 0,
                                     Mux((phase == Phase.SCAN) & s2_en, used + popcount, used)))
        crowded = Signal()
        m.d.sync += crowded.eq(used_next >= self.prune_at)
        prune_step = Signal()
        m.d.comb += prune_step.eq((phase == Phase.DECIDE) & (total >= 2) & crowded)
        m.d.comb += [self.prune_step.eq(prune_step), self.cand_pr.eq(cand_pr)]
        prune = Signal()        # prune cand_idx in this decode's UPDATE
        pr_decay = Signal()     # several active: step 5's Pr decay applies
        # Eq. (3): the decay of eq. (2) on T_ini, which holds through the decode, so
        # that its pipeline has T_ini' ready long before DECIDE stores it. (A unit of
        # its own rather than decay() alone: its Pr half has constant inputs and goes,
        # and yosys maps the unit 24 LUTs smaller.)
        m.submodules.initial_threshold = tu_ini = ThresholdUpdate(tw=p.tw)
        m.d.comb += [
            tu_ini.t.eq(self.t_ini), tu_ini.t_min.eq(self.t_min),
            tu_ini.gamma_shift.eq(self.gamma_shift), tu_ini.pr_hold.eq(1),
            self.t_ini_new.eq(tu_ini.t_new),
            self.t_ini_we.eq((phase == Phase.DECIDE) & ~create),
        ]

        # The active list of this decode (the decoder stores it).
        out_count = self.out_count
        append = self.append
        append_idx = self.append_idx
        m.d.comb += self.count_next.eq(Mux(phase == Phase.NORM, 0, out_count + append))
        m.d.sync += out_count.eq(self.count_next)

        m.d.comb += [self.res_full.eq(absorb),
                     self.res_pruned_idx.eq(cand_idx), self.res_created_idx.eq(free_idx)]
        # used counts in every SCAN cycle; the decoders store it in DECIDE only, and
        # zero before then keeps the count from reaching them at every step.
        with m.If(phase == Phase.DECIDE):
            m.d.comb += self.res_used.eq(used)
        with m.If(phase == Phase.DECIDE):
            m.d.sync += [prune.eq(prune_step & self.prune), pr_decay.eq(total >= 2)]
            with m.If(create):
                m.d.comb += [append.eq(1), append_idx.eq(free_idx)]
        # A create past the scanned words raises H by one word (the decoder stores it).
        m.d.comb += [self.rows_we.eq((phase == Phase.DECIDE) & create & ~hole),
                     self.rows_new.eq(rows + 1)]

        # ---------------------------------------------------------------- UPDATE walk
        # The walk: the item (a lane, and in it the list's position lpos) to read in
        # the next cycle; item 0 is found in DECIDE, item i+1 in UPDATE cycle i. The
        # positions start at 0 (the scan's last cycle sets them back) and step past
        # each item walked.
        with m.If((phase == Phase.SCAN) & self.scan_end):
            m.d.sync += [q.eq(0) for q in lpos]
        cur_lane = Signal(range(max(2, L)))
        nonempty = [c != 0 for c in cnt]
        first_lane, _ = _first(m, nonempty, "first")
        later = [Signal(name=f"later{l}") for l in range(L)]
        for l in range(L):
            m.d.comb += later[l].eq(nonempty[l] & (cur_lane < l) if l else 0)
        next_lane, _ = _first(m, later, "next")
        more = Signal()             # the current lane has items left
        m.d.comb += more.eq(_pick([lpos[l] < cnt[l] for l in range(L)], cur_lane))
        item_lane = Signal.like(cur_lane)
        with m.If(phase == Phase.DECIDE):
            m.d.comb += item_lane.eq(first_lane)
        with m.Elif(more):
            m.d.comb += item_lane.eq(cur_lane)
        with m.Else():
            m.d.comb += item_lane.eq(next_lane)
        item_addr = Signal(aw)
        with m.If((phase == Phase.DECIDE) & absorb):
            near_lane_bits = near_idx[:lb] if lb else C(0, 1)
            m.d.comb += item_addr.eq(near_idx >> lb)
            m.d.comb += item_lane.eq(near_lane_bits)
        with m.Else():
            m.d.comb += item_addr.eq(_pick([lst[1].data for lst in lists], item_lane))
        # The item is one to update: item 0 unless a neuron is created, item k + 1 in
        # UPDATE cycle k while k + 1 < u.
        item_valid = Signal()
        m.d.comb += item_valid.eq(Mux(phase == Phase.DECIDE, ~create,
                                      (phase == Phase.UPDATE) & (k + 1 < updates)))
        with m.If(item_valid):
            m.d.sync += cur_lane.eq(item_lane)
            for l in range(L):
                with m.If(item_lane == l):
                    m.d.sync += lpos[l].eq(lpos[l] + 1)

        # The update pipeline (UPDATE_LATENCY cycles from an item's walk to its write):
        # the item registered (the list's LUT RAM and the walk's compare stay off the
        # block RAM's address), read in the next cycle; the word of its lane,
        # READ_LATENCY cycles after the read, registered and zero unless an item to
        # update (an event-driven simulator pays for every change).
        rd_valid = delay(m, item_valid, 1, "item_valid")
        rd_lane = delay(m, item_lane, 1, "item_lane")
        rd_item = delay(m, item_addr, 1, "item_addr")
        # The item is the pruned neuron (prune and pruned_idx hold from DECIDE on).
        is_pruned = Signal()
        m.d.sync += is_pruned.eq(prune & (index(rd_item, rd_lane) == cand_idx))
        x_valid = delay(m, rd_valid, READ_LATENCY, "read_valid")
        x_lane = delay(m, rd_lane, READ_LATENCY, "read_lane")
        old = Signal(NeuronLayout(p))
        m.d.sync += old.eq(Mux(x_valid, _pick([d.as_value() for d in self.rd_data], x_lane), 0))
        m.submodules.centre_update = cu = CentreUpdate(dims=n, cw=p.cw, tw=p.tw)
        m.submodules.threshold_update = tu = ThresholdUpdate(tw=p.tw)
        assert cu.latency == tu.latency
        m.d.comb += [cu.s[i].eq(s_c[i]) for i in range(n)]
        m.d.comb += [cu.c[i].eq(old.c[i]) for i in range(n)]
        m.d.comb += [cu.t.eq(old.t), cu.alpha_shift.eq(self.alpha_shift)]
        m.d.comb += [self.mul_a[i].eq(cu.mul_a[i]) for i in range(n)]
        m.d.comb += [self.mul_b[i].eq(cu.mul_b[i]) for i in range(n)]
        m.d.comb += [cu.product[i].eq(self.product[i]) for i in range(n)]
        m.d.comb += [
            tu.t.eq(old.t), tu.t_min.eq(self.t_min), tu.gamma_shift.eq(self.gamma_shift),
            tu.pr.eq(old.pr), tu.pr_min.eq(self.pr_min), tu.eta_shift.eq(self.eta_shift),
            tu.pr_hold.eq(~pr_decay),
        ]
        # The word written back: eqs. (1), (2) and step 5, or zero for the pruned neuron.
        new = Signal(NeuronLayout(p))
        m.d.comb += [new.c[i].eq(cu.c_new[i]) for i in range(n)]
        m.d.comb += [new.t.eq(tu.t_new), new.pr.eq(tu.pr_new), new.valid.eq(1)]
        upd_lat = UPDATE_LATENCY - 1     # to the written word's register
        assert upd_lat == 1 + READ_LATENCY + 1 + cu.latency
        w_pruned = delay(m, is_pruned, upd_lat - 2, "is_pruned")
        wr_word = Signal(NeuronLayout(p))
        m.d.sync += wr_word.eq(Mux(w_pruned, 0, new))
        u_valid = delay(m, x_valid, UPDATE_LATENCY - READ_LATENCY - 1, "upd_valid")
        u_lane = delay(m, x_lane, UPDATE_LATENCY - READ_LATENCY - 1, "upd_lane")
        u_addr = delay(m, rd_item, UPDATE_LATENCY - 1, "upd_addr")
        u_pruned = delay(m, w_pruned, 1, "wr_pruned")
        u_idx = Signal(ib)
        m.d.comb += u_idx.eq(index(u_addr, u_lane))
        with m.If((phase == Phase.UPDATE) & u_valid):
            with m.If(u_pruned):
                m.d.comb += self.set_pruned.eq(1)
            with m.Else():
                m.d.comb += [append.eq(1), append_idx.eq(u_idx)]

        # The word that port B writes: zero in CLEAR, the created neuron in DECIDE
        # (C = S, T = T_ini, Pr = 1), the update pipeline's word in UPDATE.
        created = Signal(NeuronLayout(p))
        m.d.comb += [created.c[i].eq(s_c[i]) for i in range(n)]
        m.d.comb += [created.t.eq(self.t_ini), created.pr.eq(PR_ONE), created.valid.eq(1)]
        write_word = Signal(NeuronLayout(p))
        with m.Switch(phase):
            with m.Case(Phase.DECIDE):
                m.d.comb += write_word.eq(created)
            with m.Case(Phase.UPDATE):
                m.d.comb += write_word.eq(wr_word)

        # ---------------------------------------------------------------- memory ports
        free_lane_bits = free_idx[:lb] if lb else C(0, 1)
        for l in range(L):
            m.d.comb += self.rd_addr[l].eq(Mux(rd_valid & (rd_lane == l), rd_item, scan_rd))
            m.d.comb += self.wr_data[l].eq(write_word)
            with m.Switch(phase):
                with m.Case(Phase.CLEAR):
                    m.d.comb += [self.wr_addr[l].eq(k), self.wr_en[l].eq(1)]
                with m.Case(Phase.DECIDE):
                    m.d.comb += [self.wr_addr[l].eq(free_idx >> lb),
                                 self.wr_en[l].eq(create & (free_lane_bits == l))]
                with m.Case(Phase.UPDATE):
                    m.d.comb += [self.wr_addr[l].eq(u_addr),
                                 self.wr_en[l].eq(u_valid & (u_lane == l))]
        return m
