"""Neuron unit (Fig. 4): the lanes that scan the memory, the trackers, and the update
pass that applies eqs. (1), (2) and step 5 to the active neurons.

It holds only what one decode needs (the trackers, the per-bank lists of active
neurons, the update walk): what outlives a decode (the high-water mark H, the LFSR,
the results and the ACTIVE list) is the decoder's state
(:class:`~.decoder_state.DecoderState`), which the unit reads as inputs and updates
through the strobes below, so that one unit can serve several decoders in turn
(:class:`~.decode_engine.DecodeEngine`).

Its stages, each a component of its own, by phase:

=========== ==========================================================================
SCAN        the read of word k of every bank (k < R, R = ceil(H/L) for the high-water
            mark H: every neuron from H on is unused); per lane a
            :class:`~.scan.MatchTest` (step 2's distance, step 4's d < T); the
            :class:`~.scan.ScanTrackers` (the lowest unused neuron, the nearest, the
            pruning candidate, the count in use) and the :class:`~.scan.ActiveLists`,
            ``SCAN_LATENCY`` cycles after the read
DECIDE      :class:`Decision` (create, the nearest for a full memory, or the active
            neurons; step 5's draw) and eq. (3)'s
            :class:`~.threshold_update.ThresholdUpdate`
UPDATE      :class:`~.update_walk.UpdateWalk` (one neuron a cycle),
            :class:`~.update_walk.UpdateRead`, eq. (1)'s
            :class:`~.centre_update.CentreUpdate`, eq. (2)'s and step 5's
            :class:`~.threshold_update.ThresholdUpdate`,
            :class:`~.update_walk.WriteBack`, ``UPDATE_LATENCY`` cycles after the walk
all         :class:`MemoryPorts`: port A's address, port B's write (CLEAR's zeros, the
            created neuron, the updated ones)
=========== ==========================================================================

:mod:`~.scan` and :mod:`~.update_walk` give the stages of each pipeline and the
registers between them.
"""

from amaranth import *
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from ..contract.params import PR_BITS, PR_ONE, READ_LATENCY, SCAN_LATENCY, SHIFT_BITS
from .centre_update import CentreUpdate
from .control import Phase, counter_bits
from .memory import NeuronLayout, check_params, neuron_place
from .scan import ActiveLists, MatchTest, ScanTrackers
from .threshold_update import ThresholdUpdate, delay
from .update_walk import UpdateRead, UpdateWalk, WriteBack

__all__ = ["NeuronUnit", "Decision", "MemoryPorts", "learning_members", "memory_members",
           "decision_members", "shared_members"]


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
    address and read data, port B's address, write word and enable, and ``wr_at_rd``:
    port B writes the address port A reads (one comparator per engine; the memory
    zeroes that read, :class:`~.memory.NeuronMemory`)."""
    p = params
    aw = max(1, (p.depth - 1).bit_length())
    layout = NeuronLayout(p)
    return {
        "rd_addr": Out(aw).array(p.lanes),
        "rd_data": In(layout).array(p.lanes),
        "wr_addr": Out(aw).array(p.lanes),
        "wr_data": Out(layout).array(p.lanes),
        "wr_en": Out(1).array(p.lanes),
        "wr_at_rd": Out(1).array(p.lanes),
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


class Decision(wiring.Component):
    """DECIDE: steps 3 to 5's choices from what the scan tracked. No neuron active: a
    create if one is free (step 3), else the nearest neuron takes S (the memory is
    full: ``absorb``); otherwise the active neurons are updated and, with several active
    and enough in use, step 5 draws rnd() for the candidate.

    Parameters
    ----------
    params : DecoderParams

    Attributes
    ----------
    decide : In(1)
        The phase is DECIDE.
    count : In array, one per lane
        The active lists' counts.
    cand_found, free_found, hole, crowded : In(1)
        From :class:`~.scan.ScanTrackers`.
    prune : In(1)
        The pruning unit's draw: rnd() > the candidate's Pr (valid with ``prune_step``).
    rows : In(range(depth + 1))
        R (the decoder's H, in words per bank).
    create, absorb : Out(1)
    updates : Out(index_bits + 1)
        u, the neurons to update: the active ones, or 1 (absorb).
    prune_step : Out(1)
        Step the LFSR: several active and used >= PRUNE_AT.
    prune_victim : Out(1)
        Registered in DECIDE: the candidate is pruned in this decode's UPDATE.
    pr_decay : Out(1)
        Registered in DECIDE: several active, step 5's Pr decay applies.
    rows_we, rows_new : Out
        A create past the scanned words raises H by one word.
    """

    def __init__(self, params):
        self.params = p = check_params(params)
        super().__init__({
            "decide": In(1),
            "count": In(range(p.depth + 1)).array(p.lanes),
            "cand_found": In(1),
            "free_found": In(1),
            "hole": In(1),
            "crowded": In(1),
            "prune": In(1),
            "rows": In(range(p.depth + 1)),
            "create": Out(1),
            "absorb": Out(1),
            "updates": Out(p.index_bits + 1),
            "prune_step": Out(1),
            "prune_victim": Out(1),
            "pr_decay": Out(1),
            "rows_we": Out(1),
            "rows_new": Out(range(p.depth + 1)),
        })

    def elaborate(self, platform):
        m = Module()
        cnt = list(self.count)
        rows, create, absorb, decide = self.rows, self.create, self.absorb, self.decide
        total = Signal(self.params.index_bits + 1)
        m.d.comb += total.eq(sum(cnt[1:], cnt[0]))
        # "None active" is ~cand_found (a register: the scan found an active neuron),
        # not total == 0, which would put the lanes' count sum in front of the create's
        # write enable and the walk's first item.
        m.d.comb += [
            create.eq(~self.cand_found & self.free_found),
            absorb.eq(~self.cand_found & ~self.free_found),
            self.updates.eq(Mux(absorb, 1, total)),
            self.prune_step.eq(decide & (total >= 2) & self.crowded),
        ]
        with m.If(decide):
            m.d.sync += [self.prune_victim.eq(self.prune_step & self.prune),
                         self.pr_decay.eq(total >= 2)]
        # A create past the scanned words raises H by one word (the decoder stores it).
        m.d.comb += [self.rows_we.eq(decide & create & ~self.hole),
                     self.rows_new.eq(rows + 1)]
        return m


class MemoryPorts(wiring.Component):
    """The neuron unit's side of the memory in every phase: port A reads the scan's row
    in every bank, or the update's item in its bank; port B writes zeros in CLEAR, the
    created neuron in DECIDE (C = S, T = T_ini, Pr = 1; step 3) and the updated words
    in UPDATE.

    Parameters
    ----------
    params : DecoderParams

    Attributes
    ----------
    phase : In(3)
    k : In
        The phase's counter: the scan's row, CLEAR's word.
    s : In(unsigned(cw)) array
        S with the centre's fraction bits.
    t_ini : In(unsigned(tw))
    create : In(1)
    free_idx : In(index_bits)
        The neuron a create takes.
    read_valid, read_lane, read_addr : In
        The update's read (:class:`~.update_walk.UpdateRead`).
    update_valid, update_lane, update_addr, update_word : In
        The update's write (:class:`~.update_walk.WriteBack`).
    rd_addr, wr_addr, wr_data, wr_en, wr_at_rd : Out arrays, one per bank
        As :func:`memory_members`.
    """

    def __init__(self, params):
        self.params = p = check_params(params)
        aw = max(1, (p.depth - 1).bit_length())
        lane = range(max(2, p.lanes))
        mem = memory_members(p)
        super().__init__({
            "phase": In(3),
            "k": In(counter_bits(p.depth, p.index_bits)),
            "s": In(unsigned(p.cw)).array(p.dims),
            "t_ini": In(unsigned(p.tw)),
            "create": In(1),
            "free_idx": In(p.index_bits),
            "read_valid": In(1),
            "read_lane": In(lane),
            "read_addr": In(aw),
            "update_valid": In(1),
            "update_lane": In(lane),
            "update_addr": In(aw),
            "update_word": In(NeuronLayout(p)),
            **{name: mem[name] for name in ("rd_addr", "wr_addr", "wr_data", "wr_en",
                                            "wr_at_rd")},
        })

    def elaborate(self, platform):
        m = Module()
        p = self.params
        phase, k, create = self.phase, self.k, self.create
        scan_rd = Signal(len(self.rd_addr[0]))
        m.d.comb += scan_rd.eq(k)
        created = Signal(NeuronLayout(p))
        m.d.comb += [created.c[i].eq(self.s[i]) for i in range(p.dims)]
        m.d.comb += [created.t.eq(self.t_ini), created.pr.eq(PR_ONE), created.valid.eq(1)]
        write_word = Signal(NeuronLayout(p))
        with m.Switch(phase):
            with m.Case(Phase.DECIDE):
                m.d.comb += write_word.eq(created)
            with m.Case(Phase.UPDATE):
                m.d.comb += write_word.eq(self.update_word)
        free_addr, free_lane_bits = neuron_place(p, self.free_idx)
        for l in range(p.lanes):
            m.d.comb += self.rd_addr[l].eq(
                Mux(self.read_valid & (self.read_lane == l), self.read_addr, scan_rd))
            m.d.comb += self.wr_data[l].eq(write_word)
            with m.Switch(phase):
                with m.Case(Phase.CLEAR):
                    m.d.comb += [self.wr_addr[l].eq(k), self.wr_en[l].eq(1)]
                with m.Case(Phase.DECIDE):
                    m.d.comb += [self.wr_addr[l].eq(free_addr),
                                 self.wr_en[l].eq(create & (free_lane_bits == l))]
                with m.Case(Phase.UPDATE):
                    m.d.comb += [self.wr_addr[l].eq(self.update_addr), self.wr_en[l].eq(
                        self.update_valid & (self.update_lane == l))]
            m.d.comb += self.wr_at_rd[l].eq(self.wr_en[l] & (self.wr_addr[l] == self.rd_addr[l]))
        return m


class NeuronUnit(wiring.Component):
    """Datapath of one ARM decoder: its stages (the module's table) and their wiring.

    Parameters
    ----------
    params : DecoderParams
    """

    def __init__(self, params):
        self.params = p = check_params(params)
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
        # S with the centre's fraction bits, from the normaliser in SCAN's first cycle
        # (the product of NORM's operands comes out then).
        s_c = [Signal(p.cw, name=f"s_c{i}") for i in range(p.dims)]
        with m.If((self.phase == Phase.SCAN) & (self.k == 0)):
            m.d.sync += [s_c[i].eq(self.s[i] << p.centre_frac) for i in range(p.dims)]
        trackers, lists = self._scan(m, s_c)
        decision = self._decide(m, trackers, lists)
        read, write_back = self._update(m, s_c, trackers, lists, decision)
        self._active_list(m, trackers, decision, write_back)
        self._memory_ports(m, s_c, trackers, decision, read, write_back)
        return m

    def _scan(self, m, s_c):
        """SCAN cycle k reads word k of every bank (k < R); the trackers and the lists take
        it in cycle k + SCAN_LATENCY (the read, then the lanes' match tests)."""
        p = self.params
        phase = self.phase
        assert SCAN_LATENCY == READ_LATENCY + MatchTest.latency
        aw = len(self.rd_addr[0])
        scan_read = Signal()
        m.d.comb += scan_read.eq((phase == Phase.SCAN) & (self.k < self.rows))
        tracked = delay(m, scan_read, SCAN_LATENCY, "scan_en")
        row = delay(m, self.k[:aw], SCAN_LATENCY, "scan_addr")
        track = Signal()
        m.d.comb += track.eq((phase == Phase.SCAN) & tracked)
        m.submodules.trackers = tr = ScanTrackers(p)
        m.submodules.lists = lists = ActiveLists(p)
        m.d.comb += [
            tr.start.eq(phase == Phase.NORM), tr.track.eq(track), tr.rows.eq(self.rows),
            tr.addr.eq(row), tr.prune_at.eq(self.prune_at),
            lists.clear.eq(phase == Phase.NORM), lists.push.eq(track), lists.addr.eq(row),
            lists.rewind.eq((phase == Phase.SCAN) & self.scan_end),
        ]
        for l in range(p.lanes):
            m.submodules[f"match{l}"] = mt = MatchTest(p)
            m.d.comb += [mt.s[i].eq(s_c[i]) for i in range(p.dims)]
            m.d.comb += [
                mt.word.eq(self.rd_data[l]),
                tr.valid[l].eq(mt.valid), tr.active[l].eq(mt.active),
                tr.d[l].eq(mt.distance), tr.pr[l].eq(mt.pr), lists.active[l].eq(mt.active),
            ]
        return tr, lists

    def _decide(self, m, tr, lists):
        """DECIDE's choices, eq. (3) and the results the decoder stores."""
        p = self.params
        decide = self.phase == Phase.DECIDE
        m.submodules.decision = dc = Decision(p)
        m.d.comb += [
            dc.decide.eq(decide), dc.cand_found.eq(tr.cand_found),
            dc.free_found.eq(tr.free_found), dc.hole.eq(tr.hole), dc.crowded.eq(tr.crowded),
            dc.prune.eq(self.prune), dc.rows.eq(self.rows),
            self.create.eq(dc.create), self.updates.eq(dc.updates),
            self.prune_step.eq(dc.prune_step), self.cand_pr.eq(tr.cand_pr),
            self.rows_we.eq(dc.rows_we), self.rows_new.eq(dc.rows_new),
        ]
        m.d.comb += [dc.count[l].eq(lists.count[l]) for l in range(p.lanes)]
        # Eq. (3): the decay of eq. (2) on T_ini, which holds through the decode, so
        # that its pipeline has T_ini' ready long before DECIDE stores it. (A unit of
        # its own rather than decay() alone: its Pr half has constant inputs and goes,
        # and yosys maps the unit 24 LUTs smaller.)
        m.submodules.initial_threshold = tu_ini = ThresholdUpdate(tw=p.tw)
        m.d.comb += [
            tu_ini.t.eq(self.t_ini), tu_ini.t_min.eq(self.t_min),
            tu_ini.gamma_shift.eq(self.gamma_shift), tu_ini.pr_hold.eq(1),
            self.t_ini_new.eq(tu_ini.t_new),
            self.t_ini_we.eq(decide & ~dc.create),
        ]
        m.d.comb += [self.res_full.eq(dc.absorb), self.res_pruned_idx.eq(tr.cand_idx),
                     self.res_created_idx.eq(tr.free_idx)]
        # used counts in every SCAN cycle; the decoders store it in DECIDE only, and
        # zero before then keeps the count from reaching them at every step.
        with m.If(decide):
            m.d.comb += self.res_used.eq(tr.used)
        return dc

    def _update(self, m, s_c, tr, lists, dc):
        """UPDATE: the walk, the read, eqs. (1), (2) and step 5's Pr decay, the write-back
        (``UPDATE_LATENCY`` cycles from the walk to the write)."""
        p = self.params
        n = p.dims
        m.submodules.walk = walk = UpdateWalk(p)
        m.d.comb += [
            walk.decide.eq(self.phase == Phase.DECIDE),
            walk.update.eq(self.phase == Phase.UPDATE),
            walk.k.eq(self.k), walk.updates.eq(dc.updates), walk.create.eq(dc.create),
            walk.absorb.eq(dc.absorb), walk.near_idx.eq(tr.near_idx),
            lists.step.eq(walk.valid), lists.step_lane.eq(walk.lane),
        ]
        for l in range(p.lanes):
            m.d.comb += [walk.count[l].eq(lists.count[l]), walk.left[l].eq(lists.left[l]),
                         walk.data[l].eq(lists.data[l])]

        m.submodules.update_read = rd = UpdateRead(p)
        m.d.comb += [
            rd.item_valid.eq(walk.valid), rd.item_lane.eq(walk.lane),
            rd.item_addr.eq(walk.addr),
            rd.prune.eq(dc.prune_victim), rd.cand_idx.eq(tr.cand_idx),
        ]
        m.d.comb += [rd.rd_data[l].eq(self.rd_data[l]) for l in range(p.lanes)]

        old = rd.word
        m.submodules.centre_update = cu = CentreUpdate(dims=n, cw=p.cw, tw=p.tw)
        m.submodules.threshold_update = tu = ThresholdUpdate(tw=p.tw)
        m.d.comb += [cu.s[i].eq(s_c[i]) for i in range(n)]
        m.d.comb += [cu.c[i].eq(old.c[i]) for i in range(n)]
        m.d.comb += [cu.t.eq(old.t), cu.alpha_shift.eq(self.alpha_shift)]
        m.d.comb += [self.mul_a[i].eq(cu.mul_a[i]) for i in range(n)]
        m.d.comb += [self.mul_b[i].eq(cu.mul_b[i]) for i in range(n)]
        m.d.comb += [cu.product[i].eq(self.product[i]) for i in range(n)]
        m.d.comb += [
            tu.t.eq(old.t), tu.t_min.eq(self.t_min), tu.gamma_shift.eq(self.gamma_shift),
            tu.pr.eq(old.pr), tu.pr_min.eq(self.pr_min), tu.eta_shift.eq(self.eta_shift),
            tu.pr_hold.eq(~dc.pr_decay),
        ]

        m.submodules.write_back = wb = WriteBack(p)
        m.d.comb += [
            wb.update.eq(self.phase == Phase.UPDATE), wb.read_addr.eq(rd.addr),
            wb.is_pruned.eq(rd.is_pruned), wb.word_valid.eq(rd.word_valid),
            wb.word_lane.eq(rd.word_lane), wb.t_new.eq(tu.t_new), wb.pr_new.eq(tu.pr_new),
        ]
        m.d.comb += [wb.c_new[i].eq(cu.c_new[i]) for i in range(n)]
        return rd, wb

    def _memory_ports(self, m, s_c, tr, dc, rd, wb):
        """The memory ports in every phase (:class:`MemoryPorts`)."""
        p = self.params
        m.submodules.ports = ports = MemoryPorts(p)
        m.d.comb += [
            ports.phase.eq(self.phase), ports.k.eq(self.k), ports.t_ini.eq(self.t_ini),
            ports.create.eq(dc.create), ports.free_idx.eq(tr.free_idx),
            ports.read_valid.eq(rd.valid), ports.read_lane.eq(rd.lane),
            ports.read_addr.eq(rd.addr),
            ports.update_valid.eq(wb.valid), ports.update_lane.eq(wb.lane),
            ports.update_addr.eq(wb.addr), ports.update_word.eq(wb.word),
        ]
        m.d.comb += [ports.s[i].eq(s_c[i]) for i in range(p.dims)]
        for l in range(p.lanes):
            m.d.comb += [self.rd_addr[l].eq(ports.rd_addr[l]),
                         self.wr_addr[l].eq(ports.wr_addr[l]),
                         self.wr_data[l].eq(ports.wr_data[l]),
                         self.wr_en[l].eq(ports.wr_en[l]),
                         self.wr_at_rd[l].eq(ports.wr_at_rd[l])]

    def _active_list(self, m, tr, dc, wb):
        """The active list of this decode (the decoder stores it): the created neuron in
        DECIDE, each updated one as it is written back."""
        out_count, append, append_idx = self.out_count, self.append, self.append_idx
        # append arrives late (the search's verdict): it selects between two sums the
        # carry chain makes from the register alone, instead of entering the chain
        m.d.comb += self.count_next.eq(Mux(self.phase == Phase.NORM, 0,
                                           Mux(append, out_count + 1, out_count)))
        m.d.sync += out_count.eq(self.count_next)
        with m.If((self.phase == Phase.DECIDE) & dc.create):
            m.d.comb += [append.eq(1), append_idx.eq(tr.free_idx)]
        with m.If(wb.append):
            m.d.comb += [append.eq(1), append_idx.eq(wb.index)]
        m.d.comb += self.set_pruned.eq(wb.set_pruned)
