"""SCAN of the neuron unit (Fig. 4, steps 2 to 4): each lane's match test, the trackers,
and the per-bank lists of the active neurons.

SCAN cycle k reads word k of every bank; the word is tracked ``SCAN_LATENCY`` cycles
later: its data comes ``READ_LATENCY`` cycles after the read (the block RAM, then a
register), the distance two cycles after that (:class:`~.distance.ManhattanDistance`:
the terms, then their sum), the compare with T in the next (:class:`MatchTest`); the
trackers and the lists take the lanes' results in the cycle after (:class:`ScanTrackers`,
:class:`ActiveLists`). Each of those stages holds one carry chain or two.
"""

from amaranth import *
from amaranth.lib import wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In, Out

from ..contract.params import PR_BITS
from .distance import ManhattanDistance
from .memory import NeuronLayout, check_params, neuron_index
from .threshold_update import delay

__all__ = ["MatchTest", "ScanTrackers", "ActiveLists", "first_set", "argmin", "pick"]


def first_set(m, bits, name):
    """Add to ``m`` the index of the lowest set bit of ``bits`` (a list of 1-bit values)
    and whether any is set; return both."""
    idx = Signal(range(max(2, len(bits))), name=f"{name}_idx")
    anyb = Signal(name=f"{name}_any")
    for i in reversed(range(len(bits))):
        with m.If(bits[i]):
            m.d.comb += idx.eq(i)
    m.d.comb += anyb.eq(Cat(*bits).any())
    return idx, anyb


def pick(values, index):
    """``values[index]``; with one value, that value (an index signal is at least one
    bit wide, and an Array indexed out of range would cost a gate per bit)."""
    return values[0] if len(values) == 1 else Array(values)[index]


def argmin(m, keys, enables, name):
    """Add to ``m`` a tree that finds the smallest enabled key, the lowest lane on a tie;
    return (key, lane, any enabled)."""
    lane = range(max(2, len(keys)))
    items = [(keys[i], C(i, lane), enables[i]) for i in range(len(keys))]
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


class MatchTest(wiring.Component):
    """One lane's match test: step 2's distance d(S, C_j), then step 4's test d < T_j of
    a neuron in use, registered with the word's T, Pr and valid bit.

    The results are those of the ``word`` and ``s`` of ``latency`` cycles before: the
    distance's two stages (the terms |S_i - C_i|, their sum), then the compare, each
    stage a carry chain or two.

    Parameters
    ----------
    params : DecoderParams

    Attributes
    ----------
    s : In(unsigned(cw)) array
        S with the centre's fraction bits.
    word : In(NeuronLayout(params))
        The word read from the lane's bank.
    valid : Out(1)
        The neuron is in use.
    active : Out(1)
        In use and d < T: the neuron is active.
    distance : Out(unsigned(tw))
        Its distance d.
    pr : Out(unsigned(PR_BITS))
        Its Pr.
    """

    #: Cycles from ``word`` to its results: the distance, then the compare.
    latency = ManhattanDistance.latency + 1

    def __init__(self, params):
        self.params = p = check_params(params)
        super().__init__({
            "s": In(unsigned(p.cw)).array(p.dims),
            "word": In(NeuronLayout(p)),
            "valid": Out(1),
            "active": Out(1),
            "distance": Out(unsigned(p.tw)),
            "pr": Out(unsigned(PR_BITS)),
        })

    def elaborate(self, platform):
        m = Module()
        p = self.params
        m.submodules.manhattan = dist = ManhattanDistance(dims=p.dims, cw=p.cw)
        m.d.comb += [dist.s[i].eq(self.s[i]) for i in range(p.dims)]
        m.d.comb += [dist.c[i].eq(self.word.c[i]) for i in range(p.dims)]
        # the word beside its distance
        word = delay(m, self.word, dist.latency, "word")
        m.d.sync += [
            self.valid.eq(word.valid),
            self.active.eq(word.valid & (dist.d < word.t)),
            self.distance.eq(dist.d),
            self.pr.eq(word.pr),
        ]
        return m


class ScanTrackers(wiring.Component):
    """What the scan keeps of the tracked words: the neuron a create takes (the lowest
    unused index), the nearest neuron (which takes S when the memory is full), the
    pruning candidate (the active neuron of lowest Pr, step 5's victim, lowest index on a
    tie) and the count of neurons in use.

    Parameters
    ----------
    params : DecoderParams

    Attributes
    ----------
    start : In(1)
        Set up for a scan (NORM): none in use, none found, the free neuron word R of
        bank 0 if the memory has it.
    track : In(1)
        The lanes' results are those of bank row ``addr``.
    rows : In(range(depth + 1))
        R, the words per bank that the scan reads.
    addr : In
        The row tracked.
    valid, active, d, pr : In arrays, one per lane
        The lanes' match tests (:class:`MatchTest`).
    prune_at : In(16)
    free_found, free_idx : Out
        A neuron a create can take, and its index.
    hole : Out(1)
        The free neuron is a hole in the scanned words (a create leaves H).
    near_idx : Out
        The nearest neuron in use.
    cand_found, cand_pr, cand_idx : Out
        An active neuron was found; the candidate's Pr and index.
    used : Out(index_bits + 1)
        Neurons in use among the tracked words.
    crowded : Out(1)
        used >= PRUNE_AT, registered with each change of used, so that in DECIDE the
        compare is not in front of the LFSR.
    """

    def __init__(self, params):
        self.params = p = check_params(params)
        L, ib = p.lanes, p.index_bits
        super().__init__({
            "start": In(1),
            "track": In(1),
            "rows": In(range(p.depth + 1)),
            "addr": In(max(1, (p.depth - 1).bit_length())),
            "valid": In(1).array(L),
            "active": In(1).array(L),
            "d": In(unsigned(p.tw)).array(L),
            "pr": In(unsigned(PR_BITS)).array(L),
            "prune_at": In(16),
            "free_found": Out(1),
            "free_idx": Out(ib),
            "hole": Out(1),
            "near_idx": Out(ib),
            "cand_found": Out(1),
            "cand_pr": Out(PR_BITS),
            "cand_idx": Out(ib),
            "used": Out(ib + 1),
            "crowded": Out(1),
        })

    def elaborate(self, platform):
        m = Module()
        p = self.params
        rows, addr = self.rows, self.addr
        valid = list(self.valid)
        used, hole = self.used, self.hole
        free_found, free_idx = self.free_found, self.free_idx
        near_found = Signal()
        near_d = Signal(p.tw)
        near_idx = self.near_idx
        cand_found, cand_pr, cand_idx = self.cand_found, self.cand_pr, self.cand_idx

        free_lane, any_free = first_set(m, [~v for v in valid], "free_lane")
        near_key, near_lane, any_vld = argmin(m, list(self.d), valid, "near")
        cand_key, cand_lane, any_act = argmin(m, list(self.pr), list(self.active), "cand")
        popcount = sum(valid[1:], valid[0].as_unsigned())

        with m.If(self.start):
            m.d.sync += [used.eq(0), near_found.eq(0), cand_found.eq(0), hole.eq(0),
                         free_found.eq(rows != p.depth), free_idx.eq(rows << p.lane_bits)]
        with m.Elif(self.track):
            m.d.sync += used.eq(used + popcount)
            with m.If(any_free & ~hole):
                m.d.sync += [hole.eq(1), free_found.eq(1),
                             free_idx.eq(neuron_index(p, addr, free_lane))]
            with m.If(any_vld & (~near_found | (near_key < near_d))):
                m.d.sync += [near_found.eq(1), near_d.eq(near_key),
                             near_idx.eq(neuron_index(p, addr, near_lane))]
            with m.If(any_act & (~cand_found | (cand_key < cand_pr))):
                m.d.sync += [cand_found.eq(1), cand_pr.eq(cand_key),
                             cand_idx.eq(neuron_index(p, addr, cand_lane))]

        used_next = Signal.like(used)
        m.d.comb += used_next.eq(Mux(self.start, 0, Mux(self.track, used + popcount, used)))
        m.d.sync += self.crowded.eq(used_next >= self.prune_at)
        return m


class ActiveLists(wiring.Component):
    """Per bank, the list of its active neurons (their addresses, in scan order), which
    the scan appends to and the update walk reads.

    One address per list, a register: the position, which the scan steps with the
    count (both from 0, one per active neuron tracked: it writes at the count) and the
    walk steps past each item it takes; so each list maps to single-port LUT RAM with
    nothing in front of its address.

    Parameters
    ----------
    params : DecoderParams

    Attributes
    ----------
    clear : In(1)
        Empty the lists (NORM).
    push : In(1)
        Append ``addr`` to the list of each ``active`` lane.
    addr : In
    active : In(1) array
    rewind : In(1)
        Positions back to 0, after any push of the cycle (SCAN's last cycle).
    step, step_lane : In
        The walk takes the item at lane ``step_lane``'s position.
    count : Out(range(depth + 1)) array
        Items in each list.
    left : Out(1) array
        The list has items past its position.
    data : Out array
        The item at each list's position.
    """

    def __init__(self, params):
        self.params = p = check_params(params)
        L, D = p.lanes, p.depth
        aw = max(1, (D - 1).bit_length())
        super().__init__({
            "clear": In(1),
            "push": In(1),
            "addr": In(aw),
            "active": In(1).array(L),
            "rewind": In(1),
            "step": In(1),
            "step_lane": In(range(max(2, L))),
            "count": Out(range(D + 1)).array(L),
            "left": Out(1).array(L),
            "data": Out(aw).array(L),
        })

    def elaborate(self, platform):
        m = Module()
        p = self.params
        L, D = p.lanes, p.depth
        cnt = list(self.count)
        lpos = [Signal(range(D + 1), name=f"list{l}_pos") for l in range(L)]
        lists = []
        for l in range(L):
            lst = Memory(shape=unsigned(len(self.addr)), depth=D, init=[])
            m.submodules[f"list{l}"] = lst
            lists.append((lst.write_port(), lst.read_port(domain="comb")))
            m.d.comb += [lists[l][0].addr.eq(lpos[l]), lists[l][1].addr.eq(lpos[l]),
                         self.data[l].eq(lists[l][1].data), self.left[l].eq(lpos[l] < cnt[l])]

        with m.If(self.clear):
            m.d.sync += [c.eq(0) for c in cnt] + [q.eq(0) for q in lpos]
        with m.Elif(self.push):
            for l in range(L):
                wp = lists[l][0]
                m.d.comb += [wp.data.eq(self.addr), wp.en.eq(self.active[l])]
                m.d.sync += [cnt[l].eq(cnt[l] + self.active[l]),
                             lpos[l].eq(lpos[l] + self.active[l])]
        with m.If(self.rewind):
            m.d.sync += [q.eq(0) for q in lpos]
        with m.If(self.step):
            for l in range(L):
                with m.If(self.step_lane == l):
                    m.d.sync += lpos[l].eq(lpos[l] + 1)
        return m
