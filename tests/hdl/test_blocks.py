"""Each RTL block on its own in Amaranth's simulator, against the golden model's own
arithmetic for it (the functions of ``hdl.contract.model`` that ``decode()`` is made
of): ``assert rtl(cases) == ref(cases)``, one block at a time, on directed cases at the
edges of the number formats and on seeded random ones (hypothesis, derandomized).

The lockstep suites (``test_rtl.py``, the cocotb ones) run the blocks together; these
name the block that breaks. ``test_mutants.py`` runs some of them on its mutants
(killer ``block``)."""

import random

import pytest
from amaranth import Elaboratable, Module, Shape
from amaranth.sim import Simulator
import hypothesis
from hypothesis import given, settings, strategies as st

from hdl.contract.lfsr import LFSR_RESET, lfsr_seed
from hdl.contract.model import (candidate, centre_update, clear_cycles, decay, decide,
                                is_active, lowest_unused, manhattan, nearest, normalise,
                                phase_cycles, pipeline_cycles, prune_draw, scan_rows,
                                update_order)
from hdl.contract.params import (MUL_LATENCY, PR_BITS, PR_ONE, RAW_BITS, READ_LATENCY,
                                 SCALE_BITS, SHIFT_BITS, UPDATE_LATENCY, DecoderParams)
from hdl.rtl.centre_update import CentreUpdate
from hdl.rtl.control import ControlUnit, Phase
from hdl.rtl.distance import ManhattanDistance
from hdl.rtl.memory import NeuronLayout, NeuronMemory
from hdl.rtl.neuron_unit import Decision, MemoryPorts
from hdl.rtl.normaliser import Normaliser
from hdl.rtl.pruning import Pruning
from hdl.rtl.scan import ActiveLists, MatchTest, ScanTrackers
from hdl.rtl.threshold_update import ThresholdUpdate
from hdl.rtl.update_walk import UpdateRead, UpdateWalk, WriteBack

#: Seeded random cases, the same in every run; a failure is reported as found, not
#: shrunk (each case list begins with the directed cases, and a shrink costs minutes).
SEEDED = settings(max_examples=12, deadline=None, derandomize=True, database=None,
                  phases=[hypothesis.Phase.explicit, hypothesis.Phase.generate])

SHAPES = {
    "N128-n2-W8-L1-F8": DecoderParams(),
    "N16-n3-W6-L4-F4": DecoderParams(neurons=16, dims=3, width=6, lanes=4, centre_frac=4),
}


@pytest.fixture(params=list(SHAPES))
def shape(request):
    return SHAPES[request.param]


def run(dut, bench, *, clock=True):
    """Run the testbench ``bench(ctx)`` on ``dut``."""
    sim = Simulator(dut)
    if clock:
        sim.add_clock(1e-6)
    sim.add_testbench(bench)
    sim.run()


def stream(dut, cases, latency, put, get, *, each=None):
    """Case k in cycle k (``put(ctx, case)``), ``get(ctx)`` in cycle k + ``latency``; the
    list of those. ``each(ctx, cycle)`` runs in every cycle after ``put``."""
    out = []

    async def bench(ctx):
        for k in range(len(cases) + latency):
            if k < len(cases):
                put(ctx, cases[k])
            if each:
                each(ctx, k)
            if k >= latency:
                out.append(get(ctx))
            await ctx.tick()
    run(dut, bench)
    return out


def pack(p, valid, t, pr, c):
    """A neuron's memory word by the contract's layout (``DecoderParams.word_layout``)."""
    lay = p.word_layout()
    word = (int(valid) << lay["valid"][0]) | (t << lay["t"][0]) | (pr << lay["pr"][0])
    for (lsb, _), ci in zip(lay["c"], c):
        word |= ci << lsb
    return word


def neurons(p, rng, valid_share=0.7):
    """A random table, as the model's neuron tuples ``(valid, t, pr, c)``."""
    def centre():
        return tuple(rng.randrange(1 << p.cw) for _ in range(p.dims))
    return [(rng.random() < valid_share, rng.randrange(1 << p.tw), rng.randrange(1 << PR_BITS),
             centre()) for _ in range(p.neurons)]


def test_memory_word_is_the_contracts_layout(shape):
    """The RTL's word (``NeuronLayout``) is the one the tests pack (``word_layout``)."""
    p = shape
    lay, fields = p.word_layout(), dict(NeuronLayout(p))
    c = fields["c"].shape
    w = Shape.cast(c.elem_shape).width
    assert [(fields["c"].offset + i * w, w) for i in range(c.length)] == lay["c"]
    for name in ("t", "pr", "valid"):
        assert (fields[name].offset, fields[name].width) == lay[name]
    assert NeuronLayout(p).size == p.word_bits


# ------------------------------------------------------------------ normaliser
RAW = st.integers(-(1 << (RAW_BITS - 1)), (1 << (RAW_BITS - 1)) - 1)
NORM_CASE = st.tuples(RAW, RAW, st.integers(0, (1 << SCALE_BITS) - 1))
NORM_EDGES = [(x, o, k) for x in (-32768, -1, 0, 255, 32767) for o in (-32768, 0, 32767)
              for k in (0, 1, 4096, (1 << SCALE_BITS) - 1)]


def normaliser_rtl(width, cases):
    """The normaliser, its product formed as the shared multiplier forms it."""
    dut = Normaliser(dims=1, width=width)
    out = []

    async def bench(ctx):
        for raw, offset, scale in cases:
            ctx.set(dut.raw[0], raw)
            ctx.set(dut.offset[0], offset)
            ctx.set(dut.scale[0], scale)
            ctx.set(dut.product[0], ctx.get(dut.mul_a[0]) * ctx.get(dut.mul_b[0]))
            out.append(ctx.get(dut.s[0]))
    run(dut, bench, clock=False)
    return out


@pytest.mark.parametrize("width", [4, 8, 16])
@SEEDED
@given(cases=st.lists(NORM_CASE, min_size=1, max_size=30))
def test_normaliser(width, cases):
    cases = NORM_EDGES + cases
    assert normaliser_rtl(width, cases) == [normalise(x, o, k, width) for x, o, k in cases]


# ------------------------------------------------------------------ distance
def vectors(dims, bits):
    return st.tuples(*[st.integers(0, (1 << bits) - 1)] * dims)


@pytest.mark.parametrize("dims,cw", [(1, 4), (2, 16), (3, 10), (8, 24)])
@SEEDED
@given(data=st.data())
def test_manhattan_distance(dims, cw, data):
    top = (1 << cw) - 1
    cases = [((0,) * dims, (top,) * dims), ((top,) * dims, (0,) * dims),
             ((5,) * dims, (5,) * dims)]
    cases += data.draw(st.lists(st.tuples(vectors(dims, cw), vectors(dims, cw)),
                                min_size=1, max_size=30))
    dut = ManhattanDistance(dims=dims, cw=cw)

    def put(ctx, case):
        for i in range(dims):
            ctx.set(dut.s[i], case[0][i])
            ctx.set(dut.c[i], case[1][i])
    rtl = stream(dut, cases, dut.latency, put, lambda ctx: ctx.get(dut.d))
    assert rtl == [manhattan(s, c) for s, c in cases]


# ------------------------------------------------------------------ eq. (1)
def centre_cases(p, rng, n):
    top = (1 << p.cw) - 1
    cases = [((top,) * p.dims, (0,) * p.dims, (1 << p.tw) - 1, 0),     # the largest step up
             ((0,) * p.dims, (top,) * p.dims, (1 << p.tw) - 1, 0),     # and down
             ((7,) * p.dims, (3,) * p.dims, 0, 3)]                      # T = 0: no step
    for _ in range(n):
        cases.append((tuple(rng.randrange(top + 1) for _ in range(p.dims)),
                      tuple(rng.randrange(top + 1) for _ in range(p.dims)),
                      rng.randrange(1 << p.tw), rng.randrange(1 << SHIFT_BITS)))
    return cases


def centre_update_rtl(p, cases):
    """The centre-update unit with its products formed ``MUL_LATENCY`` cycles after its
    operands, as the decode engine's shared multipliers do."""
    dut = CentreUpdate(dims=p.dims, cw=p.cw, tw=p.tw)
    products = []

    def put(ctx, case):
        s, c, t, a = case
        for i in range(p.dims):
            ctx.set(dut.s[i], s[i])
            ctx.set(dut.c[i], c[i])
        ctx.set(dut.t, t)
        ctx.set(dut.alpha_shift, a)

    def multiply(ctx, k):
        products.append([ctx.get(a) * ctx.get(b) for a, b in zip(dut.mul_a, dut.mul_b)])
        if k >= MUL_LATENCY:
            for i, v in enumerate(products[k - MUL_LATENCY]):
                ctx.set(dut.product[i], v)
    return stream(dut, cases, dut.latency, put,
                  lambda ctx: tuple(ctx.get(x) for x in dut.c_new), each=multiply)


@pytest.mark.parametrize("seed", [1, 2])
def test_centre_update(shape, seed):
    p = shape
    cases = centre_cases(p, random.Random(seed), 60)
    assert centre_update_rtl(p, cases) == [
        tuple(centre_update(ci, si, t, a, p.cw) for si, ci in zip(s, c))
        for s, c, t, a in cases]


# ------------------------------------------------------------------ eqs. (2), (3), step 5
def threshold_rtl(tw, cases):
    dut = ThresholdUpdate(tw=tw)

    def put(ctx, case):
        for name, v in zip(("t", "t_min", "gamma_shift", "pr", "pr_min", "eta_shift",
                            "pr_hold"), case):
            ctx.set(getattr(dut, name), v)
    return stream(dut, cases, dut.latency, put,
                  lambda ctx: (ctx.get(dut.t_new), ctx.get(dut.pr_new)))


def threshold_ref(case):
    """Eq. (2) on T; step 5's Pr decay unless held (fewer than two active). Eq. (3) is
    eq. (2) on T_ini, presented as ``t`` (the neuron unit's ``initial_threshold``)."""
    t, t_min, g, pr, pr_min, e, hold = case
    return decay(t, t_min, g), pr if hold else decay(pr, pr_min, e)


@pytest.mark.parametrize("tw", [4, 17])
@SEEDED
@given(data=st.data())
def test_threshold_update(tw, data):
    top, one = (1 << tw) - 1, PR_ONE
    shift = st.integers(0, (1 << SHIFT_BITS) - 1)
    cases = [(top, 0, 0, one, 0, 0, 0), (0, top, 7, 0, one, 7, 0),    # floors above x
             (top, top, 3, one, one, 3, 0), (5, 2, 1, 9, 3, 1, 1)]     # at the floor; held
    cases += data.draw(st.lists(st.tuples(
        st.integers(0, top), st.integers(0, top), shift, st.integers(0, one),
        st.integers(0, one), shift, st.integers(0, 1)), min_size=1, max_size=30))
    assert threshold_rtl(tw, cases) == [threshold_ref(c) for c in cases]


# ------------------------------------------------------------------ pruning unit
OPS = st.one_of(st.tuples(st.just("step"), st.integers(0, PR_ONE)),
                st.tuples(st.just("seed"), st.integers(0, PR_ONE)),
                st.tuples(st.just("idle"), st.just(0)))


def pruning_rtl(ops):
    """(state, prune) in each cycle of ``ops``; prune only where the LFSR steps."""
    dut = Pruning()

    def put(ctx, op):
        kind, v = op
        ctx.set(dut.step, kind == "step")
        ctx.set(dut.candidate_pr, v)
        ctx.set(dut.seed_en, kind == "seed")
        ctx.set(dut.seed, v)
    kinds = iter(ops)
    return stream(dut, ops, 0, put, lambda ctx: (
        ctx.get(dut.state), bool(ctx.get(dut.prune)) if next(kinds)[0] == "step" else None))


def pruning_ref(ops):
    state, out = LFSR_RESET, []
    for kind, v in ops:
        if kind == "step":
            nxt, prune = prune_draw(state, v)
            out.append((state, prune))
            state = nxt
        else:
            out.append((state, None))
            state = lfsr_seed(v) if kind == "seed" else state
    return out


@SEEDED
@given(ops=st.lists(OPS, min_size=1, max_size=60))
def test_pruning_unit(ops):
    ops = [("step", 0), ("step", PR_ONE), ("seed", 0), ("step", 0x8000)] + ops
    ops += [("step", PR_ONE // 2)] * 40      # a run of draws from the last seed
    assert pruning_rtl(ops) == pruning_ref(ops)


# ------------------------------------------------------------------ memory unit
def memory_ops(p, rng, n):
    """Per cycle and bank: port A's address and maybe a write, port B's address and
    maybe a write (the table commit and the engine's write), and (bank 0's) the read
    gate."""
    aw = p.depth - 1

    def word():
        return pack(p, rng.random() < 0.5, rng.randrange(1 << p.tw), rng.randrange(1 << 16),
                    [rng.randrange(1 << p.cw) for _ in range(p.dims)])
    return [[(rng.randint(0, aw), word() if rng.random() < 0.2 else None,
              rng.randint(0, aw), word() if rng.random() < 0.4 else None,
              rng.random() < 0.8)
             for _ in range(p.lanes)] for _ in range(n)]


def memory_rtl(p, ops, read_gate):
    """(port A's data, port B's data) per cycle and bank."""
    dut = NeuronMemory(p, read_gate=read_gate)

    def put(ctx, cycle):
        for b, (ra, wa, rb, wb, _gate) in enumerate(cycle):
            ctx.set(dut.rd_addr[b], ra)
            ctx.set(dut.a_wr_en[b], wa is not None)
            ctx.set(dut.a_wr_data[b].as_value(), wa or 0)
            ctx.set(dut.wr_addr[b], rb)
            ctx.set(dut.wr_en[b], wb is not None)
            ctx.set(dut.wr_data[b].as_value(), wb or 0)
            ctx.set(dut.wr_at_rd[b], wb is not None and rb == ra)   # as the engine says
        if read_gate:
            ctx.set(dut.rd_gate, cycle[0][4])      # one gate for every bank
    return stream(dut, ops, 0, put, lambda ctx: [
        (ctx.get(dut.rd_data[b].as_value()), ctx.get(dut.b_rd_data[b].as_value()))
        for b in range(p.lanes)])


def memory_ref(p, ops, read_gate):
    """The table as a list per bank: port A's read data READ_LATENCY cycles after its
    address, port B's one cycle after; zero after a gated read, after a read of an
    address either port writes in that cycle (a collision), and port B's after any
    write of port A."""
    banks = [[0] * p.depth for _ in range(p.lanes)]
    out = [[(0, 0)] * p.lanes for _ in ops]
    for k, cycle in enumerate(ops):
        for b, (ra, wa, rb, wb, _g) in enumerate(cycle):
            written = {a for a, w in ((ra, wa), (rb, wb)) if w is not None}
            gate = cycle[0][4] if read_gate else True
            a_data = banks[b][ra] if gate and ra not in written else 0
            b_data = banks[b][rb] if wb is None and wa is None else 0
            if k + READ_LATENCY < len(ops):
                out[k + READ_LATENCY][b] = (a_data, out[k + READ_LATENCY][b][1])
            if k + 1 < len(ops):
                out[k + 1][b] = (out[k + 1][b][0], b_data)
        for b, (ra, wa, rb, wb, _g) in enumerate(cycle):
            for a, w in ((ra, wa), (rb, wb)):
                if w is not None:
                    banks[b][a] = w
    return out


def collisions(ops):
    """(port A's, port B's) reads of an address either port writes in that cycle."""
    def hit(addr, cell):
        return any(w is not None and a == addr for a, w in ((cell[0], cell[1]),
                                                             (cell[2], cell[3])))
    cells = [cell for cycle in ops for cell in cycle]
    return (sum(hit(c[0], c) for c in cells), sum(hit(c[2], c) for c in cells))


@pytest.mark.parametrize("read_gate", [False, True])
def test_memory_unit(shape, read_gate):
    p = DecoderParams(neurons=8 * shape.lanes, dims=shape.dims, width=shape.width,
                      lanes=shape.lanes, centre_frac=shape.centre_frac)   # 8 words a bank
    ops = memory_ops(p, random.Random(3), 200)
    assert memory_rtl(p, ops, read_gate) == memory_ref(p, ops, read_gate)
    # both ports collide, with their own port's write and with the other's
    a_hits, b_hits = collisions(ops)
    assert a_hits > 10 and b_hits > 10


# ------------------------------------------------------------------ control unit
def control_rtl(p, decodes):
    """The phase of every cycle from reset: the clear after reset, then for each
    (R, u) a decode started in IDLE, then a CLEAR asked for; and the CYCLES of each."""
    dut = ControlUnit(depth=p.depth, index_bits=p.index_bits)
    phases, cycles = [], []

    async def bench(ctx):
        async def until_idle(u):
            while ctx.get(dut.phase) != Phase.IDLE:
                phases.append(Phase(ctx.get(dut.phase)).name)
                if ctx.get(dut.phase) == Phase.DECIDE:
                    ctx.set(dut.create, u == 0)
                    ctx.set(dut.updates, u)
                if ctx.get(dut.finish):
                    cycles.append(ctx.get(dut.cycles))
                await ctx.tick()
        await until_idle(0)
        for rows, u in decodes:
            ctx.set(dut.rows, rows)
            ctx.set(dut.start, 1)
            await ctx.tick()
            ctx.set(dut.start, 0)
            await until_idle(u)
        ctx.set(dut.clear, 1)
        await ctx.tick()
        ctx.set(dut.clear, 0)
        await until_idle(0)
    run(dut, bench)
    return phases, cycles


def control_ref(p, decodes):
    phases = ["CLEAR"] * clear_cycles(p)
    for rows, u in decodes:
        phases += [name for name, n in phase_cycles(rows, u) for _ in range(n)]
    return phases + ["CLEAR"] * clear_cycles(p), [pipeline_cycles(r, u) for r, u in decodes]


def test_control_unit(shape):
    p = shape
    rng = random.Random(4)
    decodes = [(0, 0), (1, 0), (1, 1), (p.depth, 2), (p.depth, p.neurons), (3, 1)]
    decodes += [(rng.randint(0, p.depth), rng.choice([0, 1, rng.randint(1, p.neurons)]))
                for _ in range(6)]
    assert control_rtl(p, decodes) == control_ref(p, decodes)


# ------------------------------------------------------------------ neuron unit: SCAN
def test_match_test(shape):
    """Step 2's distance and step 4's test, with a threshold at the distance (not active)
    and one above it (active), words not in use with a large T, and random words."""
    p = shape
    rng = random.Random(5)
    cases = []
    for _ in range(80):
        s = tuple(rng.randrange(1 << p.cw) for _ in range(p.dims))
        c = tuple(rng.randrange(1 << p.cw) for _ in range(p.dims))
        d = manhattan(s, c)
        t = rng.choice([d, d + 1, max(d - 1, 0), rng.randrange(1 << p.tw), (1 << p.tw) - 1])
        t = min(t, (1 << p.tw) - 1)
        cases.append((s, (rng.random() < 0.7, t, rng.randrange(PR_ONE), c)))
    dut = MatchTest(p)

    def put(ctx, case):
        s, word = case
        for i in range(p.dims):
            ctx.set(dut.s[i], s[i])
        ctx.set(dut.word.as_value(), pack(p, *word))
    rtl = stream(dut, cases, dut.latency, put, lambda ctx: (
        ctx.get(dut.valid), ctx.get(dut.active), ctx.get(dut.distance), ctx.get(dut.pr)))
    ref = []
    for s, (valid, t, pr, c) in cases:
        d = manhattan(s, c)
        ref.append((int(valid), int(is_active(d, t, valid)), d, pr))
    assert rtl == ref


def scan(p, rng):
    """One scan's tracked words: R rows of L lanes of (valid, active, d, pr), an active
    neuron in use, distances and Pr often tied (the lowest index wins)."""
    rows = rng.randint(1, p.depth)
    share = rng.choice([0.0, 0.5, 0.95, 1.0])
    words = []
    for _ in range(rows * p.lanes):
        valid = rng.random() < share
        words.append((valid, valid and rng.random() < 0.3,
                      rng.choice([3, 7, rng.randrange(1 << p.tw)]),
                      rng.choice([100, rng.randrange(PR_ONE)])))
    return rows, words


def trackers_rtl(p, rows, words, prune_at):
    dut = ScanTrackers(p)
    out = {}

    async def bench(ctx):
        ctx.set(dut.rows, rows)
        ctx.set(dut.prune_at, prune_at)
        ctx.set(dut.start, 1)
        await ctx.tick()
        ctx.set(dut.start, 0)
        for r in range(rows):
            for _gap in range(r % 3 == 1):     # a cycle with no word tracked
                await ctx.tick()
            ctx.set(dut.track, 1)
            ctx.set(dut.addr, r)
            for l in range(p.lanes):
                valid, active, d, pr = words[r * p.lanes + l]
                for name, v in (("valid", valid), ("active", active), ("d", d), ("pr", pr)):
                    ctx.set(getattr(dut, name)[l], v)
            await ctx.tick()
            ctx.set(dut.track, 0)
        for name in ("free_found", "free_idx", "hole", "near_idx", "cand_found", "cand_pr",
                     "cand_idx", "used", "crowded"):
            out[name] = ctx.get(getattr(dut, name))
    run(dut, bench)
    return out


def trackers_ref(p, rows, words, prune_at):
    """Neurons from R * L on are unused (they lie past the high-water mark)."""
    valid = [w[0] for w in words] + [False] * (p.neurons - len(words))
    d = [w[2] for w in words] + [0] * (p.neurons - len(words))
    pr = [w[3] for w in words]
    active = [j for j, w in enumerate(words) if w[1]]
    used = sum(valid)
    free_found = used < p.neurons
    free_idx = lowest_unused(valid, len(words), used) if free_found else 0
    return {"free_found": int(free_found), "free_idx": free_idx,
            "hole": int(free_found and free_idx < len(words)),
            "near_idx": nearest(d, valid) if used else 0,
            "cand_found": int(bool(active)),
            "cand_pr": pr[candidate(active, pr)] if active else 0,
            "cand_idx": candidate(active, pr) if active else 0,
            "used": used, "crowded": int(used >= prune_at)}


@pytest.mark.parametrize("seed", range(4))
def test_scan_trackers(shape, seed):
    """The lowest unused neuron (a hole, or word R of bank 0), the nearest, step 5's
    candidate and the count in use; outputs not defined (no neuron found) compare as 0
    only where the RTL leaves them at their reset in NORM."""
    p = shape
    rng = random.Random(seed)
    for _ in range(3):
        rows, words = scan(p, rng)
        prune_at = rng.choice([0, len(words) // 2, p.neurons])
        rtl = trackers_rtl(p, rows, words, prune_at)
        ref = trackers_ref(p, rows, words, prune_at)
        if not ref["used"]:
            rtl["near_idx"] = 0          # no neuron in use: nothing nearest
        if not ref["free_found"]:
            rtl["free_idx"] = 0          # memory full: no free neuron
        if not ref["cand_found"]:
            rtl["cand_pr"] = rtl["cand_idx"] = 0
        assert rtl == ref


# ------------------------------------------------------------------ neuron unit: UPDATE
class ListsAndWalk(Elaboratable):
    """The active lists and the walk, wired as the neuron unit wires them."""

    def __init__(self, p):
        self.lists, self.walk = ActiveLists(p), UpdateWalk(p)

    def elaborate(self, platform):
        m = Module()
        m.submodules.lists, m.submodules.walk = lists, walk = self.lists, self.walk
        m.d.comb += [lists.step.eq(walk.valid), lists.step_lane.eq(walk.lane)]
        for l in range(len(lists.count)):
            m.d.comb += [walk.count[l].eq(lists.count[l]), walk.left[l].eq(lists.left[l]),
                         walk.data[l].eq(lists.data[l])]
        return m


def walk_rtl(p, rows, active, kind, near_idx):
    """The neurons the walk finds, as indices, after a scan of ``rows`` rows whose
    active neurons are ``active``; ``kind``: update, absorb (memory full) or create."""
    dut = ListsAndWalk(p)
    lists, walk = dut.lists, dut.walk
    found = []

    async def bench(ctx):
        ctx.set(lists.clear, 1)
        await ctx.tick()
        ctx.set(lists.clear, 0)
        for r in range(rows):
            ctx.set(lists.push, 1)
            ctx.set(lists.addr, r)
            for l in range(p.lanes):
                ctx.set(lists.active[l], r * p.lanes + l in active)
            ctx.set(lists.rewind, r == rows - 1)     # the scan's last cycle
            await ctx.tick()
        ctx.set(lists.push, 0)
        ctx.set(lists.rewind, 0)
        u = 1 if kind == "absorb" else 0 if kind == "create" else len(active)
        ctx.set(walk.updates, u)
        ctx.set(walk.create, kind == "create")
        ctx.set(walk.absorb, kind == "absorb")
        ctx.set(walk.near_idx, near_idx)
        ctx.set(walk.decide, 1)
        for k in range(-1, u + UPDATE_LATENCY - 1):      # DECIDE, then UPDATE's cycles
            if k >= 0:
                ctx.set(walk.decide, 0)
                ctx.set(walk.update, 1)
                ctx.set(walk.k, k)
            if ctx.get(walk.valid):
                found.append(ctx.get(walk.addr) * p.lanes + ctx.get(walk.lane))
            await ctx.tick()
    run(dut, bench)
    return found


@pytest.mark.parametrize("seed", range(3))
def test_active_lists_and_update_walk(shape, seed):
    """Every active neuron once, in the model's update order (by bank, then address);
    the nearest alone when the memory is full; none for a create."""
    p = shape
    rng = random.Random(seed)
    for _ in range(4):
        rows = rng.randint(1, p.depth)
        scanned = rows * p.lanes
        active = sorted(rng.sample(range(scanned), rng.randint(1, min(scanned, 9))))
        assert walk_rtl(p, rows, set(active), "update", 0) == update_order(active, p.lanes)
    near = rng.randrange(p.neurons)
    assert walk_rtl(p, p.depth, set(), "absorb", near) == [near]
    assert walk_rtl(p, 2, set(), "create", 0) == []


def decision_cases(p, rng, n):
    """(counts per lane, free_found, hole, crowded, prune, rows, H): consistent with a
    scan of R = rows words per bank (the free neuron a hole, or word R of bank 0)."""
    cases = []
    for _ in range(n):
        rows = rng.randint(1, p.depth)
        total = rng.choice([0, 0, 1, 2, rng.randint(0, rows * p.lanes)])
        counts = [0] * p.lanes
        for _ in range(total):
            counts[rng.randrange(p.lanes)] += 1
        hole = rng.random() < 0.5 or rows == p.depth
        free = hole and rng.random() < 0.8 or rows < p.depth
        high = rng.randint((rows - 1) * p.lanes + 1, rows * p.lanes)
        cases.append((counts, free, hole and free, rng.random() < 0.5, rng.random() < 0.5,
                      rows, high))
    return cases


def test_decision(shape):
    p = shape
    cases = decision_cases(p, random.Random(6), 200)
    dut = Decision(p)
    rtl = []

    async def bench(ctx):
        for counts, free, hole, crowded, prune, rows, _high in cases:
            for l, c in enumerate(counts):
                ctx.set(dut.count[l], c)
            for name, v in (("cand_found", sum(counts) > 0), ("free_found", free),
                            ("hole", hole), ("crowded", crowded), ("prune", prune),
                            ("rows", rows), ("decide", 1)):
                ctx.set(getattr(dut, name), v)
            out = {name: ctx.get(getattr(dut, name)) for name in
                   ("create", "absorb", "updates", "prune_step", "rows_we", "rows_new")}
            if not out["rows_we"]:
                out["rows_new"] = None       # stored only with rows_we
            await ctx.tick()
            out.update(prune_victim=ctx.get(dut.prune_victim), pr_decay=ctx.get(dut.pr_decay))
            rtl.append(out)
    run(dut, bench)
    ref = []
    for counts, free, hole, crowded, prune, rows, high in cases:
        create, full, updated, draw = decide(sum(counts), free, crowded)
        # the created neuron: a hole below H, or word R of bank 0, which raises H
        j = 0 if hole else rows * p.lanes
        new_rows = scan_rows(p, max(high, j + 1))
        rows_we = create and new_rows != rows
        ref.append({"create": int(create), "absorb": int(full), "updates": updated,
                    "prune_step": int(draw), "rows_we": int(rows_we),
                    "rows_new": new_rows if rows_we else None,
                    "prune_victim": int(draw and prune), "pr_decay": int(updated >= 2)})
    assert rtl == ref


def test_update_read(shape):
    """The walk's item registered (the read's address), its lane's word READ_LATENCY
    cycles after the read and registered (zero for no item), and the pruned test (of
    the read's address whatever its valid bit: the write-back uses it only with it)."""
    p = shape
    rng = random.Random(7)
    table = neurons(p, rng)
    items = [(rng.random() < 0.8, rng.randrange(p.neurons)) for _ in range(120)]
    prune, cand = 1, items[5][1]
    dut = UpdateRead(p)
    reads, rtl = [], []

    async def bench(ctx):
        ctx.set(dut.prune, prune)
        ctx.set(dut.cand_idx, cand)
        for k in range(len(items) + 4):
            valid, j = items[k] if k < len(items) else (False, 0)
            ctx.set(dut.item_valid, valid)
            ctx.set(dut.item_lane, j % p.lanes)
            ctx.set(dut.item_addr, j // p.lanes)
            # port A: each bank's word READ_LATENCY cycles after its address
            addr = [ctx.get(dut.addr) if ctx.get(dut.valid) and ctx.get(dut.lane) == l else 0
                    for l in range(p.lanes)]
            reads.append(addr)
            if k >= READ_LATENCY:
                for l, a in enumerate(reads[k - READ_LATENCY]):
                    ctx.set(dut.rd_data[l].as_value(), pack(p, *table[a * p.lanes + l]))
            rtl.append((ctx.get(dut.valid), ctx.get(dut.addr) * p.lanes + ctx.get(dut.lane),
                        ctx.get(dut.is_pruned), ctx.get(dut.word.as_value())))
            await ctx.tick()
    run(dut, bench)
    ref = [(0, 0, 0, 0)] * 4 + [(0, 0, 0, 0)] * len(items)
    for t, (valid, j) in enumerate(items):
        read = ref[t + 1]
        ref[t + 1] = (int(valid), j if valid else 0, read[2], read[3])
        ref[t + 2] = ref[t + 2][:2] + (int(prune and j == cand),) + ref[t + 2][3:]
        ref[t + 4] = ref[t + 4][:3] + (pack(p, *table[j]) if valid else 0,)
    # the read's address is defined only with its valid bit
    rtl = [(v, j if v else 0, q, w) for v, j, q, w in rtl]
    assert rtl == ref[:len(rtl)]


def test_write_back(shape):
    """The word of eqs. (1), (2) and step 5 (valid), or zero for the pruned neuron, with
    its bank and address and the active list's entry, UPDATE_LATENCY cycles after the
    walk; each input taken in its cycle of the pipeline."""
    p = shape
    rng = random.Random(8)
    items = []
    for _ in range(100):
        j = rng.randrange(p.neurons)
        items.append((rng.random() < 0.8, j, rng.random() < 0.1,
                      tuple(rng.randrange(1 << p.cw) for _ in range(p.dims)),
                      rng.randrange(1 << p.tw), rng.randrange(1 << PR_BITS)))
    dut = WriteBack(p)
    rtl = []
    offsets = {"read_addr": 1, "is_pruned": 2, "word": READ_LATENCY + 1,
               "new": UPDATE_LATENCY - 1}

    async def bench(ctx):
        ctx.set(dut.update, 1)
        for k in range(len(items) + UPDATE_LATENCY):
            def item(name, k=k):
                t = k - offsets[name]
                none = (False, 0, False, (0,) * p.dims, 0, 0)
                return items[t] if 0 <= t < len(items) else none
            ctx.set(dut.read_addr, item("read_addr")[1] // p.lanes)
            ctx.set(dut.is_pruned, item("is_pruned")[2])
            ctx.set(dut.word_valid, item("word")[0])
            ctx.set(dut.word_lane, item("word")[1] % p.lanes)
            _, _, _, c, t, pr = item("new")
            for i in range(p.dims):
                ctx.set(dut.c_new[i], c[i])
            ctx.set(dut.t_new, t)
            ctx.set(dut.pr_new, pr)
            if k >= UPDATE_LATENCY:
                j = ctx.get(dut.addr) * p.lanes + ctx.get(dut.lane)
                rtl.append((ctx.get(dut.valid), j, ctx.get(dut.word.as_value()),
                            ctx.get(dut.append), ctx.get(dut.index), ctx.get(dut.set_pruned)))
            await ctx.tick()
    run(dut, bench)
    ref = []
    for valid, j, pruned, c, t, pr in items:
        # the pruned neuron leaves the table: valid, T, Pr and C zero (decode())
        word = 0 if pruned else pack(p, True, t, pr, c)
        ref.append((int(valid), j, word, int(valid and not pruned),
                    j if valid and not pruned else 0, int(valid and pruned)))
    assert rtl == ref


def test_memory_ports(shape):
    """Port A: the scan's row in every bank, or the update's item in its bank; port B:
    CLEAR's zero in every bank, the created neuron (C = S, T = T_ini, Pr = 1) in its
    bank, the update's word in its bank."""
    p = shape
    rng = random.Random(9)
    dut = MemoryPorts(p)
    rtl, ref = [], []
    cases = []
    for _ in range(150):
        cases.append({"phase": rng.choice([Phase.CLEAR, Phase.IDLE, Phase.NORM, Phase.SCAN,
                                           Phase.DECIDE, Phase.UPDATE]),
                      "k": rng.randrange(p.depth), "create": rng.random() < 0.5,
                      "free_idx": rng.randrange(p.neurons), "t_ini": rng.randrange(1 << p.tw),
                      "s": [rng.randrange(1 << p.cw) for _ in range(p.dims)],
                      "read": (rng.random() < 0.5, rng.randrange(p.neurons)),
                      "update": (rng.random() < 0.5, rng.randrange(p.neurons),
                                 rng.randrange(1 << p.word_bits))})

    async def bench(ctx):
        for case in cases:
            for name in ("phase", "k", "create", "free_idx", "t_ini"):
                ctx.set(getattr(dut, name), case[name])
            for i in range(p.dims):
                ctx.set(dut.s[i], case["s"][i])
            (rv, rj), (uv, uj, uw) = case["read"], case["update"]
            ctx.set(dut.read_valid, rv)
            ctx.set(dut.read_lane, rj % p.lanes)
            ctx.set(dut.read_addr, rj // p.lanes)
            ctx.set(dut.update_valid, uv)
            ctx.set(dut.update_lane, uj % p.lanes)
            ctx.set(dut.update_addr, uj // p.lanes)
            ctx.set(dut.update_word.as_value(), uw)
            rtl.append([(ctx.get(dut.rd_addr[l]), ctx.get(dut.wr_en[l]),
                         ctx.get(dut.wr_addr[l]) if ctx.get(dut.wr_en[l]) else None,
                         ctx.get(dut.wr_data[l].as_value()) if ctx.get(dut.wr_en[l]) else None,
                         ctx.get(dut.wr_at_rd[l]))
                        for l in range(p.lanes)])
    run(dut, bench, clock=False)
    for case in cases:
        (rv, rj), (uv, uj, uw) = case["read"], case["update"]
        phase, k, j = case["phase"], case["k"], case["free_idx"]
        banks = []
        for l in range(p.lanes):
            rd = rj // p.lanes if rv and rj % p.lanes == l else k
            write = None
            if phase == Phase.CLEAR:
                write = (k, 0)
            elif phase == Phase.DECIDE and case["create"] and j % p.lanes == l:
                # step 3: the new neuron at the lowest unused index (decode())
                write = (j // p.lanes, pack(p, True, case["t_ini"], PR_ONE, case["s"]))
            elif phase == Phase.UPDATE and uv and uj % p.lanes == l:
                write = (uj // p.lanes, uw)
            at_rd = int(write is not None and write[0] == rd)
            banks.append((rd, int(write is not None)) + (write or (None, None)) + (at_rd,))
        ref.append(banks)
    assert rtl == ref
    assert any(b[-1] for c in ref for b in c) and any(not b[-1] and b[1] for c in ref for b in c)
