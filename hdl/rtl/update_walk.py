"""UPDATE of the neuron unit (Fig. 4, steps 4 and 5): the walk of the active lists, the
read of each neuron it finds, and its write-back.

The walk finds one neuron a cycle; each is written back ``UPDATE_LATENCY`` cycles
later, through stages that each hold one carry chain or two and put a register on
either side of every block RAM and multiplier: the walk's register (:class:`UpdateRead`:
the list's LUT RAM and the walk's compare stay off the block RAM's address), the read
(``READ_LATENCY``: the block RAM, then its register), the word of its lane, registered;
then eqs. (1), (2) and step 5's Pr decay (:class:`~.centre_update.CentreUpdate`,
:class:`~.threshold_update.ThresholdUpdate`: S - C and the differences, the product and
the shifts, the rate shift and the subtractions), C + step and the saturation into the
written word's register (:class:`WriteBack`). The neurons of one update are all
different, so no write is ever read back inside the pipeline.
"""

from amaranth import *
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from ..contract.params import PR_BITS, READ_LATENCY, UPDATE_LATENCY
from .centre_update import CentreUpdate
from .control import counter_bits
from .memory import NeuronLayout, check_params, neuron_index, neuron_place
from .scan import first_set, pick
from .threshold_update import ThresholdUpdate, delay

__all__ = ["UpdateWalk", "UpdateRead", "WriteBack"]


def _address_bits(params):
    return max(1, (params.depth - 1).bit_length())


class UpdateWalk(wiring.Component):
    """The walk: the item (a lane, and the address that its list holds at its position)
    to read in the next cycle. Item 0 is found in DECIDE, item i + 1 in UPDATE cycle i:
    the lanes in order, each list from its position 0 (the scan's last cycle sets the
    positions back). When the memory is full the one item is the nearest neuron.

    Parameters
    ----------
    params : DecoderParams

    Attributes
    ----------
    decide, update : In(1)
        The phase is DECIDE, UPDATE.
    k : In
        The phase's counter.
    updates : In(index_bits + 1)
        u, the neurons to update.
    create, absorb : In(1)
        DECIDE's choice: a create (no item), a full memory (the nearest neuron).
    near_idx : In(index_bits)
    count, left, data : In arrays, one per lane
        The lists (:class:`~.scan.ActiveLists`).
    valid : Out(1)
        The item is one to update (the lists step past it).
    lane : Out(range(max(2, lanes)))
    addr : Out
    """

    def __init__(self, params):
        self.params = p = check_params(params)
        L = p.lanes
        aw = _address_bits(p)
        super().__init__({
            "decide": In(1),
            "update": In(1),
            "k": In(counter_bits(p.depth, p.index_bits)),
            "updates": In(p.index_bits + 1),
            "create": In(1),
            "absorb": In(1),
            "near_idx": In(p.index_bits),
            "count": In(range(p.depth + 1)).array(L),
            "left": In(1).array(L),
            "data": In(aw).array(L),
            "valid": Out(1),
            "lane": Out(range(max(2, L))),
            "addr": Out(aw),
        })

    def elaborate(self, platform):
        m = Module()
        L = self.params.lanes
        cur_lane = Signal(range(max(2, L)))
        nonempty = [c != 0 for c in self.count]
        first_lane, _ = first_set(m, nonempty, "first")
        later = [Signal(name=f"later{l}") for l in range(L)]
        for l in range(L):
            m.d.comb += later[l].eq(nonempty[l] & (cur_lane < l) if l else 0)
        next_lane, _ = first_set(m, later, "next")
        more = Signal()             # the current lane has items left
        m.d.comb += more.eq(pick(list(self.left), cur_lane))
        item_lane, item_addr = self.lane, self.addr
        with m.If(self.decide):
            m.d.comb += item_lane.eq(first_lane)
        with m.Elif(more):
            m.d.comb += item_lane.eq(cur_lane)
        with m.Else():
            m.d.comb += item_lane.eq(next_lane)
        with m.If(self.decide & self.absorb):
            near_addr, near_lane = neuron_place(self.params, self.near_idx)
            m.d.comb += [item_addr.eq(near_addr), item_lane.eq(near_lane)]
        with m.Else():
            m.d.comb += item_addr.eq(pick(list(self.data), item_lane))
        # item 0 unless a neuron is created, item k + 1 in UPDATE cycle k while k + 1 < u
        m.d.comb += self.valid.eq(Mux(self.decide, ~self.create,
                                      self.update & (self.k + 1 < self.updates)))
        with m.If(self.valid):
            m.d.sync += cur_lane.eq(item_lane)
        return m


class UpdateRead(wiring.Component):
    """The read of the item that the walk found: the item registered (the read's address
    to port A: the list's LUT RAM and the walk's compare stay off the block RAM's
    address), its lane's word ``READ_LATENCY`` cycles after the read, registered and
    zero unless an item to update (an event-driven simulator pays for every change), and,
    a cycle after the read, whether it is the neuron that step 5 prunes.

    Parameters
    ----------
    params : DecoderParams

    Attributes
    ----------
    item_valid, item_lane, item_addr : In
        The walk's item (:class:`UpdateWalk`).
    prune : In(1)
        This decode prunes ``cand_idx`` (both hold from DECIDE on).
    cand_idx : In(index_bits)
    rd_data : In(NeuronLayout) array
        Port A's read data, one per bank.
    valid, lane, addr : Out
        The read, one cycle after the walk.
    is_pruned : Out(1)
        The read's item is the pruned neuron, one cycle after the read.
    word_valid, word_lane : Out
        The read's, ``READ_LATENCY`` cycles after it, beside its data.
    word : Out(NeuronLayout)
        The item's word, a cycle after ``word_valid``.
    """

    def __init__(self, params):
        self.params = p = check_params(params)
        L = p.lanes
        lane = range(max(2, L))
        super().__init__({
            "item_valid": In(1),
            "item_lane": In(lane),
            "item_addr": In(_address_bits(p)),
            "prune": In(1),
            "cand_idx": In(p.index_bits),
            "rd_data": In(NeuronLayout(p)).array(L),
            "valid": Out(1),
            "lane": Out(lane),
            "addr": Out(_address_bits(p)),
            "is_pruned": Out(1),
            "word_valid": Out(1),
            "word_lane": Out(lane),
            "word": Out(NeuronLayout(p)),
        })

    def elaborate(self, platform):
        m = Module()
        rd_valid = delay(m, self.item_valid, 1, "item_valid")
        rd_lane = delay(m, self.item_lane, 1, "item_lane")
        rd_item = delay(m, self.item_addr, 1, "item_addr")
        m.d.comb += [self.valid.eq(rd_valid), self.lane.eq(rd_lane), self.addr.eq(rd_item)]
        m.d.sync += self.is_pruned.eq(
            self.prune & (neuron_index(self.params, rd_item, rd_lane) == self.cand_idx))
        x_valid = delay(m, rd_valid, READ_LATENCY, "read_valid")
        x_lane = delay(m, rd_lane, READ_LATENCY, "read_lane")
        m.d.comb += [self.word_valid.eq(x_valid), self.word_lane.eq(x_lane)]
        m.d.sync += self.word.eq(
            Mux(x_valid, pick([d.as_value() for d in self.rd_data], x_lane), 0))
        return m


class WriteBack(wiring.Component):
    """The write-back of an updated neuron: the word of eqs. (1), (2) and step 5, or zero
    for the pruned neuron, into a register, with the address and the lane it goes to;
    and, for the active list, the neuron's index (or, for the pruned one, a strobe).

    Each input is taken in its own cycle of the update pipeline, counted from the
    walk's (t): ``read_addr`` in t + 1, ``is_pruned`` in t + 2, ``word_valid`` and
    ``word_lane`` in t + 3, the updated values in t + 7; the outputs are those of the
    item of t in t + ``UPDATE_LATENCY``.

    Parameters
    ----------
    params : DecoderParams

    Attributes
    ----------
    update : In(1)
        The phase is UPDATE.
    read_addr, is_pruned, word_valid, word_lane : In
        From :class:`UpdateRead` (its ``addr``, ``is_pruned``, ``word_valid``,
        ``word_lane``).
    c_new, t_new, pr_new : In
        Eqs. (1), (2) and step 5's Pr decay of the item.
    valid, lane, addr, word : Out
        The write: an item to update, its bank, its address and its new word.
    append, index : Out
        Append the neuron to the active list (UPDATE).
    set_pruned : Out(1)
        The pruned neuron is written (UPDATE).
    """

    def __init__(self, params):
        self.params = p = check_params(params)
        lane = range(max(2, p.lanes))
        super().__init__({
            "update": In(1),
            "read_addr": In(_address_bits(p)),
            "is_pruned": In(1),
            "word_valid": In(1),
            "word_lane": In(lane),
            "c_new": In(unsigned(p.cw)).array(p.dims),
            "t_new": In(unsigned(p.tw)),
            "pr_new": In(unsigned(PR_BITS)),
            "valid": Out(1),
            "lane": Out(lane),
            "addr": Out(_address_bits(p)),
            "word": Out(NeuronLayout(p)),
            "append": Out(1),
            "index": Out(p.index_bits),
            "set_pruned": Out(1),
        })

    def elaborate(self, platform):
        m = Module()
        p = self.params
        upd_lat = UPDATE_LATENCY - 1     # to the written word's register
        assert upd_lat == 1 + READ_LATENCY + 1 + CentreUpdate.latency
        assert CentreUpdate.latency == ThresholdUpdate.latency
        new = Signal(NeuronLayout(p))
        m.d.comb += [new.c[i].eq(self.c_new[i]) for i in range(p.dims)]
        m.d.comb += [new.t.eq(self.t_new), new.pr.eq(self.pr_new), new.valid.eq(1)]
        w_pruned = delay(m, self.is_pruned, upd_lat - 2, "is_pruned")
        wr_word = self.word
        m.d.sync += wr_word.eq(Mux(w_pruned, 0, new))
        u_valid = delay(m, self.word_valid, UPDATE_LATENCY - READ_LATENCY - 1, "upd_valid")
        u_lane = delay(m, self.word_lane, UPDATE_LATENCY - READ_LATENCY - 1, "upd_lane")
        u_addr = delay(m, self.read_addr, UPDATE_LATENCY - 1, "upd_addr")
        u_pruned = delay(m, w_pruned, 1, "wr_pruned")
        m.d.comb += [self.valid.eq(u_valid), self.lane.eq(u_lane), self.addr.eq(u_addr)]
        with m.If(self.update & u_valid):
            with m.If(u_pruned):
                m.d.comb += self.set_pruned.eq(1)
            with m.Else():
                m.d.comb += [self.append.eq(1),
                             self.index.eq(neuron_index(p, u_addr, u_lane))]
        return m
