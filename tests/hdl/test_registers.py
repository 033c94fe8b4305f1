"""The register file (``hdl.rtl.registers.RegisterFile``) on its own in Amaranth's
simulator, case by case against a reference computed from the register map:
``assert rtl(case) == ref(case)``.

A case is a sequence of bus requests (with BUSY, the strobes, and the hardware's values
on the ``status`` and ``port`` fields). Each request's outcome is its read data, its
error bit, the cycles to its acknowledge, and what the register file hands the hardware
(strobes, port writes, ``load``); after the case, every stored field's value. The
reference applies the map's access rules (``hdl.contract.regmap``), which
``test_the_reference_answers_as_the_golden_model`` checks against the golden model.
"""

import random
from dataclasses import dataclass, field

import pytest
from amaranth.sim import Simulator

from hdl.contract.model import SLVERR, ArmDecoderModel
from hdl.contract.params import DecoderParams
from hdl.contract.regmap import register_map
from hdl.rtl.registers import RegisterFile

SHAPES = {"N8-n3-L2": DecoderParams(neurons=8, dims=3, lanes=2),
          "N128-n2-L1": DecoderParams()}
INIT = {"T_INI": 0x1234, "RATES": 0x030201}


@dataclass(frozen=True)
class Request:
    addr: int
    write: bool = False
    data: int = 0
    strb: int = 0xF
    busy: bool = False


@dataclass
class Outcome:
    rdata: int
    err: bool
    cycles: int
    effects: dict = field(default_factory=dict)


def _hardware_values(regmap, seed=1):
    """A value for each status and port field (what the hardware shows)."""
    rng = random.Random(seed)
    return {(r.kind if r.window else r.name, f.name): rng.getrandbits(f.width)
            for r in regmap for f in r.fields if f.action in ("status", "port")}


# ----------------------------------------------------------------- the reference
def ref(regmap, requests, init=INIT):
    """The outcomes and the final stored fields by the map's rules."""
    stored = {(r.name, f.name): (f.get(init[r.name]) if r.name in init else f.init)
              for r in regmap for f in r.fields if f.action == "stored"}
    hw = _hardware_values(regmap)
    outcomes = []
    for q in requests:
        r = regmap.by_offset.get(q.addr)
        if not q.write:
            outcomes.append(Outcome(0, True, 1) if r is None else
                            Outcome(_ref_read(r, stored, hw), False, 1))
        elif (r is None or r.access == "ro" or q.busy or q.strb != 0xF
              or not r.accepts(q.data)):
            outcomes.append(Outcome(0, True, 1))
        else:
            outcomes.append(_ref_write(r, q.data, stored))
    return outcomes, {k: _unsigned(v, regmap, k) for k, v in stored.items()}


def _ref_read(r, stored, hw):
    word = 0
    for f in r.fields:
        word = f.put(word, _ref_field(r, f, stored, hw))
    return word


def _ref_field(r, f, stored, hw):
    """What a read of field ``f`` of ``r`` returns, by the field's action."""
    if f.action == "stored":
        return stored[r.name, f.name]
    if f.action == "const":
        return f.value
    if f.action == "strobe":
        return 0
    if f.action == "status":
        return hw[(r.kind if r.window else r.name), f.name]
    return hw[r.name, f.name]


def _ref_write(r, data, stored):
    effects = {(r.name, "w_stb"): 1}
    cycles = 1
    for f in r.fields:
        bits = f.get(data) & ((1 << f.width) - 1)
        if f.action == "stored":
            stored[r.name, f.name] = bits & ((1 << f.storage_width) - 1)
            cycles = 3 if f.loads else cycles
        elif f.action == "strobe" and bits:
            effects[r.name, f.name, "stb"] = 1
            cycles = 3 if f.loads else cycles
        elif f.action == "port":
            effects[r.name, f.name, "w_stb"] = 1
            if bits:            # (the RTL's record keeps what is high)
                effects[r.name, f.name, "w_data"] = bits
    if cycles == 3:
        effects["load"] = 1
    return Outcome(0, False, cycles, effects)


def _unsigned(value, regmap, key):
    return value & ((1 << regmap[key[0]].field(key[1]).storage_width) - 1)


# ----------------------------------------------------------------- the RTL
def rtl(regmap, requests, init=INIT):
    """The same requests on the RegisterFile in Amaranth's simulator."""
    dut = RegisterFile(regmap, init=init)
    hw = _hardware_values(regmap)
    outcomes = []
    stored = {}

    def port(reg, name):
        return getattr(getattr(dut, reg), name)

    async def bench(ctx):
        for (reg, name), value in hw.items():
            ctx.set(port(reg, name).r_data, value)
        for q in requests:
            outcomes.append(await _request(ctx, dut, q))
        for r in regmap:
            for f in r.fields:
                if f.action == "stored":
                    stored[r.name, f.name] = ctx.get(port(r.name, f.name).data) & (
                        (1 << f.storage_width) - 1)

    sim = Simulator(dut)
    sim.add_clock(1e-6)
    sim.add_testbench(bench)
    sim.run()
    return outcomes, stored


async def _request(ctx, dut, q):
    """One request, held until its acknowledge; what the hardware saw meanwhile."""
    bus = dut.bus
    for sig, value in ((bus.valid, 1), (bus.write, q.write), (bus.addr, q.addr),
                       (bus.wdata, q.data), (bus.wstrb, q.strb), (dut.busy, q.busy)):
        ctx.set(sig, value)
    effects = {}
    cycles = 0
    while not ctx.get(bus.ack):
        _record(ctx, dut, effects)
        await ctx.tick()
        cycles += 1
        if cycles > 8:
            raise AssertionError(f"no acknowledge for {q}")
    outcome = Outcome(ctx.get(bus.rdata), bool(ctx.get(bus.err)), cycles, effects)
    ctx.set(bus.valid, 0)
    ctx.set(dut.busy, 0)
    await ctx.tick()
    if ctx.get(bus.rdata) or ctx.get(bus.err):
        raise AssertionError("rdata and err must be zero outside the acknowledge cycle")
    return outcome


def _record(ctx, dut, effects):
    """The strobes and port writes that are high now (their last value)."""
    if ctx.get(dut.load):
        effects["load"] = 1
    for path, member, value in dut.signature.flatten(dut):
        if member.flow.name != "Out" or path[0] in ("bus", "load"):
            continue
        name = path[-1]
        if name == "w_data":            # valid with its w_stb
            strobe = getattr(getattr(dut, path[0]), path[1]).w_stb
            if not ctx.get(strobe) or not ctx.get(value):
                continue
        if name in ("w_stb", "stb", "w_data") and ctx.get(value):
            effects[tuple(path) if len(path) == 3 else (path[0], name)] = ctx.get(value)


# ----------------------------------------------------------------- the cases
def _writable(regmap):
    return [r for r in regmap if r.access == "rw"]


def _cases(regmap, p):
    fixed = [r for r in regmap if not r.window]
    window = [r for r in regmap if r.window]
    unmapped = [0x03C, 0x054, 0x05C, 0x07C, 0x0FC, 0x100, 0x7FC, 0xFFC, 0x002, 0x011,
                0x800 + 4 * len(window), 0x800 + 4 * len(window) + 1]
    unmapped = [a for a in unmapped if a not in regmap.by_offset]
    every_read = [Request(r.offset) for r in regmap]
    patterns = (0xFFFFFFFF, 0xA5A5A5A5, 0x5A5A5A5A, 0x00000001)
    writes = [Request(r.offset, True, v) for r in _writable(regmap) for v in patterns
              if r.name != "TABLE_INDEX"]
    return {
        "every register reads its reset value": every_read,
        "every rw register written and read back": [
            q for w in writes for q in (w, Request(w.addr))],
        "writes while busy are refused, nothing changes": [
            Request(w.addr, True, w.data, busy=True) for w in writes] + every_read,
        "partial strobes are refused": [
            Request(w.addr, True, w.data, strb=s) for w in writes[::4]
            for s in (0x0, 0x1, 0x7, 0xE)] + every_read,
        "unmapped addresses": [q for a in unmapped
                               for q in (Request(a), Request(a, True, 0xFFFFFFFF))],
        "read-only registers refuse writes": [
            Request(r.offset, True, 0xFFFFFFFF) for r in regmap if r.access == "ro"]
            + every_read,
        "TABLE_INDEX below N loads, N and more are refused": [
            Request(regmap.addr("TABLE_INDEX"), True, v)
            for v in (p.neurons - 1, p.neurons, 0xFFFF, 0x10000 | 3, 3, 0xFFFFFFFF, 0)]
            + [Request(regmap.addr("TABLE_INDEX"))],
        "strobes pulse, read as 0, NEXT loads": [
            Request(regmap.addr(name), True, v) for name, v in
            (("CTRL", 1), ("CTRL", 2), ("CTRL", 3), ("CTRL", 0xC), ("TABLE_CTRL", 1),
             ("TABLE_CTRL", 2), ("TABLE_CTRL", 3), ("TABLE_CTRL", 0))]
            + [Request(regmap.addr("CTRL")), Request(regmap.addr("TABLE_CTRL"))],
        "a seeded random mix": _random_mix(regmap, fixed, unmapped),
    }


def _random_mix(regmap, fixed, unmapped):
    rng = random.Random(3)
    addrs = [r.offset for r in regmap] + unmapped
    return [Request(rng.choice(addrs), rng.random() < 0.5, rng.getrandbits(32),
                    rng.choice((0xF, 0xF, 0xF, 0x3)), rng.random() < 0.2)
            for _ in range(120)]


CASES = [(shape, name) for shape in SHAPES
         for name in _cases(register_map(SHAPES[shape]), SHAPES[shape])]


@pytest.mark.parametrize("shape,case", CASES, ids=[f"{s}: {c}" for s, c in CASES])
def test_register_file(shape, case):
    p = SHAPES[shape]
    regmap = register_map(p)
    requests = _cases(regmap, p)[case]
    assert rtl(regmap, requests) == ref(regmap, requests)


@pytest.mark.parametrize("shape", list(SHAPES))
def test_the_reference_answers_as_the_golden_model(shape):
    """The reference's rules are the golden model's: the same response to every request
    that is not BUSY (the model never is), and after a write of a register with stored
    fields, the same value of them read back."""
    p = SHAPES[shape]
    regmap = register_map(p)
    model = ArmDecoderModel(p)
    for case, requests in _cases(regmap, p).items():
        for q in (q for q in requests if not q.busy):
            r = regmap.by_offset.get(q.addr)
            (outcome,), _ = ref(regmap, [q])
            if not q.write:
                assert outcome.err == (model.read(q.addr)[1] == SLVERR), (case, q)
                continue
            assert outcome.err == (model.write(q.addr, q.data, q.strb) == SLVERR), (case, q)
            stored = [f for f in (r.fields if r else ()) if f.action == "stored"]
            if stored and not outcome.err:
                mask = sum(f.mask for f in stored)
                assert model.read(q.addr)[0] & mask == _stored_word(r, q.data), (case, q)


def _stored_word(r, data):
    word = 0
    for f in r.fields:
        if f.action == "stored":
            word = f.put(word, f.get(data) & ((1 << f.storage_width) - 1))
    return word


def test_a_volatile_field_takes_the_hardware_value_and_a_bus_write_wins():
    """T_INI's ``set`` stores ``set_data``; a bus write in the same cycle wins."""
    regmap = register_map(SHAPES["N8-n3-L2"])
    dut = RegisterFile(regmap, init=INIT)
    port = dut.T_INI.VALUE
    seen = []

    async def bench(ctx):
        ctx.set(port.set, 1)
        ctx.set(port.set_data, 0x0777)
        await ctx.tick()
        seen.append(ctx.get(port.data))
        bus = dut.bus
        for sig, v in ((bus.valid, 1), (bus.write, 1), (bus.addr, regmap.addr("T_INI")),
                       (bus.wdata, 0x0555), (bus.wstrb, 0xF)):
            ctx.set(sig, v)
        await ctx.tick()
        seen.append(ctx.get(port.data))

    sim = Simulator(dut)
    sim.add_clock(1e-6)
    sim.add_testbench(bench)
    sim.run()
    assert seen == [0x0777, 0x0555]


def test_the_register_file_checks_its_arguments():
    with pytest.raises(TypeError, match="RegisterMap"):
        RegisterFile({"T_INI": 1})
    with pytest.raises(ValueError, match="stored fields"):
        RegisterFile(register_map(), init={"STATUS": 1})
