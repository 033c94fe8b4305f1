"""Directed and random decoder cases, shared by every backend's test suite.

Each case takes a :class:`~tests.support.lockstep.Lockstep` (the golden model first, then one
or more RTL backends, all configured alike) and raises ``AssertionError`` when a
backend disagrees with the model or the expected event does not happen. The same
cases run on the Amaranth simulator (``tests/``) and under cocotb on Icarus and
Verilator (``cocotb_tests/``).
"""

import random

from hdl.contract.model import SLVERR as SLAVE_ERROR, decode_cycles
from hdl.contract.params import PR_ONE, LearningParams
from firmware.driver import Neuron

__all__ = ["DIRECTED", "cluster_stream", "random_learning", "random_stream"]


def top(params):
    return (1 << params.width) - 1


def empty_table(params):
    return [Neuron(False, 0, 0, [0] * params.dims)] * params.neurons


def cluster_stream(params, rng, steps, centres=4, spread=0.03):
    """Raw inputs (gain-1 normaliser: W-bit codes) around a few centres, some uniform."""
    hi = top(params)
    cs = [[rng.uniform(0.1, 0.9) for _ in range(params.dims)] for _ in range(centres)]
    for _ in range(steps):
        if rng.random() < 0.1:
            yield [rng.randrange(0, hi + 1) for _ in range(params.dims)]
        else:
            c = rng.choice(cs)
            yield [min(hi, max(0, round((x + rng.gauss(0, spread)) * hi))) for x in c]


def random_learning(rng):
    return LearningParams(t_ini=rng.choice([0.1, 0.15, 0.3]), t_min=rng.choice([0.02, 0.05]),
                          pr_min=rng.choice([0.5, 0.9]), alpha=rng.choice([1, 0.5, 0.125]),
                          gamma=rng.choice([0.5, 1 / 64]), eta=rng.choice([0.25, 1 / 128]),
                          prune_at=rng.choice([0, 0, 4]), seed=rng.randrange(1, 65536))


def random_stream(ls, rng, steps):
    """Configure ``ls`` with random learning constants and decode a random stream."""
    ls.configure(random_learning(rng))
    for x in cluster_stream(ls.params, rng, steps, centres=rng.choice([3, 6, 12])):
        ls.decode(x)
    ls.table()


def first_input(ls):
    p = ls.params
    x = [top(p) // 3] * p.dims
    r, cycles = ls.decode(x)
    assert r.created == 0 and r.active == (0,) and r.pruned is None and not r.full
    assert cycles == 8 == decode_cycles(p, 0, 0)           # H = 0: nothing to scan
    t_ini = LearningParams().registers(p)["T_INI"]
    assert ls.table()[0] == Neuron(True, t_ini, PR_ONE, [x[0] << p.centre_frac] * p.dims)


def inside_one_region(ls):
    p = ls.params
    fc, cw = p.centre_frac, p.cw
    a = [top(p) // 2] * p.dims
    ls.decode(a)
    b = [a[0] + 1] + a[1:]
    r, cycles = ls.decode(b)
    assert r.active == (0,) and r.created is None
    assert cycles == decode_cycles(p, 1, 1) == 1 + 8 + 1 + 7  # H = 1: one word per bank
    regs = LearningParams().registers(p)
    t = regs["T_INI"]
    c0 = a[0] << fc
    neuron = ls.table()[0]
    assert neuron.c[0] == c0 + ((t * ((b[0] << fc) - c0)) >> (cw + regs["ALPHA_SHIFT"]))  # eq. (1)
    assert neuron.t == t - ((t - regs["T_MIN"]) >> regs["GAMMA_SHIFT"])                   # eq. (2)


def threshold_boundary(ls):
    """d = T is outside the region (step 4's d < T); d = T - 1 is inside; with S above
    the centre in one input and then below it in every input (|S - C| of negative
    differences)."""
    p = ls.params
    c = (top(p) // 2) << p.centre_frac
    above = ([top(p) // 2 + 3] + [top(p) // 2] * (p.dims - 1), 3)
    below = ([top(p) // 2 - 3] * p.dims, 3 * p.dims)
    for x, codes in (above, below):
        d = codes << p.centre_frac               # S lies this many input codes away
        table = empty_table(p)
        table[0] = Neuron(True, d, PR_ONE, [c] * p.dims)         # T = d: not active
        table[1] = Neuron(True, d + 1, PR_ONE, [c] * p.dims)     # T = d + 1: active
        ls.write_table(table)
        r, _ = ls.decode(x)
        assert r.active == (1,) and r.created is None
        table = empty_table(p)
        table[0] = Neuron(True, d, PR_ONE, [c] * p.dims)
        ls.write_table(table)
        r, _ = ls.decode(x)
        assert r.created == 1 and r.active == (1,)


def overlapping_regions_prune(ls):
    p = ls.params
    mid = (top(p) // 2) << p.centre_frac
    big = min((1 << p.tw) - 1, 1 << p.cw)
    table = empty_table(p)
    table[1] = Neuron(True, big, 62000, [mid] * p.dims)
    table[p.neurons - 1] = Neuron(True, big, 61000, [mid] * p.dims)
    ls.write_table(table)
    ls.write("LFSR", 0x9001)          # next state 0xFC00 > 61000: the candidate goes
    r, cycles = ls.decode([top(p) // 2] * p.dims)
    assert r.pruned == p.neurons - 1 and r.active == (1,)      # the lower Pr goes
    assert cycles == decode_cycles(p, 2)
    t = ls.table()
    assert t[p.neurons - 1] == Neuron(False, 0, 0, [0] * p.dims)
    assert 58982 < t[1].pr < 62000                             # step 5's decay toward Pr_min


def several_active_below_prune_at(ls):
    p = ls.params
    mid = (top(p) // 2) << p.centre_frac
    big = min((1 << p.tw) - 1, 1 << p.cw)
    table = empty_table(p)
    for j in (0, 1, 2):
        table[j] = Neuron(True, big, 1000, [mid] * p.dims)
    ls.write_table(table)
    ls.write("PRUNE_AT", 4)                                    # three in use: no pruning
    lfsr = ls.read("LFSR")
    r, _ = ls.decode([top(p) // 2] * p.dims)
    assert r.active == (0, 1, 2) and r.pruned is None
    assert ls.read("LFSR") == lfsr                             # rnd() was not drawn


def memory_full(ls):
    p = ls.params
    # Every neuron in use, with T = 0 (d < T never holds), centres spread on dim 0.
    table = [Neuron(True, 0, PR_ONE, [(j * ((1 << p.cw) - 1)) // (p.neurons - 1)]
                    + [0] * (p.dims - 1)) for j in range(p.neurons)]
    ls.write_table(table)
    x = [(top(p) * 2) // 3] + [0] * (p.dims - 1)
    r, cycles = ls.decode(x)
    assert r.full and r.created is None and len(r.active) == 1
    assert cycles == decode_cycles(p, 1)
    assert ls.read("STATUS")[0] & 0x10


def high_water_mark(ls):
    """The scan reads ceil(H/L) words per bank: H rises with a created neuron and a
    valid word stored over the bus, a pruned or invalid word leaves it, CLEAR resets it."""
    p = ls.params
    L = p.lanes
    rows = lambda h: -(-h // L)                                # noqa: E731
    far = [0] * p.dims
    near = [top(p)] * p.dims
    r, cycles = ls.decode(far)
    assert r.created == 0 and cycles == 8
    r, cycles = ls.decode(near)
    assert r.created == 1 and cycles == rows(1) + 8
    table = empty_table(p)
    j = min(p.neurons - 1, 2 * L + 1)
    mid = (top(p) // 2) << p.centre_frac
    table[j] = Neuron(True, 1, PR_ONE, [mid] * p.dims)         # far from both inputs
    table[p.neurons - 1] = Neuron(False, 5, 7, [mid] * p.dims)  # stored, but not in use
    ls.clear()
    ls.write_table(table)
    r, cycles = ls.decode(far)                                 # neuron 0 is the lowest hole
    assert r.created == 0 and cycles == rows(j + 1) + 8
    r, cycles = ls.decode(far)
    assert r.active == (0,) and cycles == rows(j + 1) + 8 + 1 + 7
    ls.clear()
    r, cycles = ls.decode(far)
    assert r.created == 0 and cycles == 8


def clear_empties_the_table(ls):
    """CLEAR empties every word, the last bank row too, after decodes and after a full
    table stored over the bus."""
    p = ls.params
    for x in cluster_stream(p, random.Random(4), 15):
        ls.decode(x)
    ls.clear()
    assert all(not n.valid for n in ls.table())
    r, _ = ls.decode([1] * p.dims)
    assert r.created == 0
    ls.write_table([Neuron(True, 1, PR_ONE, [j % (1 << p.cw)] * p.dims)
                    for j in range(p.neurons)])
    ls.clear()
    assert ls.table() == empty_table(p)


def table_load_then_decode(ls):
    """A checkpoint load: a table written over the bus reads back equal and decodes alike."""
    p = ls.params
    rng = random.Random(11)
    table = []
    for _ in range(p.neurons):
        valid = rng.random() < 0.6
        table.append(Neuron(valid, rng.randrange(1, 1 << p.tw) if valid else 0,
                            rng.randrange(1 << 16) if valid else 0,
                            [rng.randrange(1 << p.cw) if valid else 0 for _ in range(p.dims)]))
    ls.write_table(table)
    assert ls.table() == table
    for x in cluster_stream(p, rng, 30):
        ls.decode(x)
    ls.table()


def normaliser_ranges(ls):
    """The normaliser of a range that does not start at 0: inputs inside it, at its
    ends, and beyond both (saturated to 0 and to the top code), checked through the
    centres of the neurons they create."""
    p = ls.params
    ls.configure(LearningParams(t_ini=0.02, t_min=0.01), ranges=[(-300, 500)] * p.dims)
    for v in (-1000, 2000, -300, 500, 100, -301, 501, 0):
        ls.decode([v] * p.dims)
    ls.table()


def invalid_words_never_match(ls):
    """Step 4 tests only neurons in use: words stored over the bus as not in use, with
    the largest T and their centre on the input, below a neuron in use (so inside H),
    never join U; the decode creates its neuron in the lowest of them."""
    p = ls.params
    x = [top(p) // 3] * p.dims
    table = empty_table(p)
    last = min(p.neurons - 1, 2 * p.lanes + 1)
    for j in range(last):
        table[j] = Neuron(False, (1 << p.tw) - 1, PR_ONE, [v << p.centre_frac for v in x])
    table[last] = Neuron(True, 1, PR_ONE, [top(p) << p.centre_frac] * p.dims)
    ls.clear()
    ls.write_table(table)
    assert ls.table() == table
    r, _ = ls.decode(x)
    assert r.created == 0 and r.active == (0,), r


def bus_errors_change_nothing(ls):
    """Unmapped addresses, read-only registers, a TABLE_INDEX past N and a partial
    strobe get SLVERR, and no register or neuron changes."""
    from hdl.contract.regmap import OFF_ACTIVE, register_map
    p = ls.params
    ls.decode([10] * p.dims)
    before = (ls.registers(), ls.table())
    rm = register_map(p)
    mapped = {r.offset for r in rm}
    unmapped = [a for a in (0x03C, 0x058, 0x0FC, OFF_ACTIVE + 4 * p.active_words, 0xFFC)
                if a not in mapped]
    for d in ls.drivers.values():
        for addr in unmapped:
            assert d.bus.read(addr)[1] == SLAVE_ERROR, hex(addr)
            assert d.bus.write(addr, 0xFFFFFFFF) == SLAVE_ERROR, hex(addr)
        for r in rm:
            if r.access == "ro":
                assert d.bus.write(r.offset, 0) == SLAVE_ERROR, r.name
        # past N, and past N by a value whose low index bits name a neuron
        index = d.bus.read(rm.addr("TABLE_INDEX"))
        for bad in (p.neurons, p.neurons + 1, 0xFFFF):
            assert d.bus.write(rm.addr("TABLE_INDEX"), bad) == SLAVE_ERROR
            assert d.bus.read(rm.addr("TABLE_INDEX")) == index, bad
        assert d.bus.write(rm.addr("T_MIN"), 5, strb=0b0011) == SLAVE_ERROR
    assert (ls.registers(), ls.table()) == before


#: name -> case, run in this order on a freshly configured lockstep each.
DIRECTED = {
    "first_input": first_input,
    "inside_one_region": inside_one_region,
    "threshold_boundary": threshold_boundary,
    "overlapping_regions_prune": overlapping_regions_prune,
    "several_active_below_prune_at": several_active_below_prune_at,
    "memory_full": memory_full,
    "high_water_mark": high_water_mark,
    "clear_empties_the_table": clear_empties_the_table,
    "table_load_then_decode": table_load_then_decode,
    "normaliser_ranges": normaliser_ranges,
    "invalid_words_never_match": invalid_words_never_match,
    "bus_errors_change_nothing": bus_errors_change_nothing,
}
