"""The xc2v2000 target: the coprocessor against golden models through its one bus port,
the UART board top, the build plans, the synthesis estimate and its LUT-level counter,
and the CLI's errors (``docs/fpga.md``)."""

import json
import random
import re

import pytest
from amaranth.sim import Simulator

from sim.cli import main
from hdl.contract.model import OKAY, SLVERR, ArmDecoderModel
from hdl.contract.params import DecoderParams, LearningParams
from tests.support.decoder_cases import cluster_stream
from firmware.driver import ArmDecoderDriver
from hdl.rtl.coprocessor import COPRO_ID, GLOBAL_BASE, Coprocessor, decoder_base
from hdl.rtl.memory import BLOCK_RAM_FROM
from hdl.contract.bridge import SerialBus
from hdl.rtl.bridge import BridgeTop
from sim.cosim.amaranth_backend import AmaranthBus
from hdl.flow.synth import GOAL, XC2V2000, lut_levels, synthesise
from hdl.flow.verilog import coprocessor_verilog, decoder_verilog

PA = DecoderParams(neurons=16, dims=2, lanes=1)
PB = DecoderParams(neurons=8, dims=3, width=6, lanes=2, centre_frac=4)
LA = LearningParams(t_ini=0.3, pr_min=0.5, eta=0.25)
LB = LearningParams(t_ini=0.3, t_min=0.02, gamma=0.5, pr_min=0.5, eta=0.25, seed=77)


def _write_inputs(drv, x):
    p = drv.params
    for k in range(p.input_words):
        hi = x[2 * k + 1] & 0xFFFF if 2 * k + 1 < p.dims else 0
        drv.write(f"INPUT{k}", (x[2 * k] & 0xFFFF) | (hi << 16))


def _cycles_regs(drv):
    return tuple(drv.read(n) for n in ("CYCLES", "T_INI", "LFSR", "DECODES"))


# ------------------------------------------------------------------ the coprocessor
def test_two_decoders_of_a_coprocessor_match_two_golden_models():
    bus = AmaranthBus(PA, dut=Coprocessor(decoders=[PA, PB], learning=[LA, LB]))
    rtl = [ArmDecoderDriver(bus, PA, base=decoder_base(0)),
           ArmDecoderDriver(bus, PB, base=decoder_base(1))]
    ref = [ArmDecoderDriver(ArmDecoderModel(PA, learning=LA), PA),
           ArmDecoderDriver(ArmDecoderModel(PB, learning=LB), PB)]
    for d in rtl + ref:
        d.configure(None)
    rng = random.Random(7)
    streams = [list(cluster_stream(PA, rng, 40, centres=3)),
               list(cluster_stream(PB, rng, 40, centres=5))]
    events = {"created": 0, "pruned": 0, "full": 0}
    for step in range(40):
        for k in (0, 1):            # the decoders interleave on the one port
            x = streams[k][step]
            got, want = rtl[k].decode(x), ref[k].decode(x)
            assert got == want, (k, step)
            assert _cycles_regs(rtl[k]) == _cycles_regs(ref[k]), (k, step)
            events["created"] += want.created is not None
            events["pruned"] += want.pruned is not None
            events["full"] += want.full
    assert events["created"] and events["pruned"] and events["full"]
    for k in (0, 1):
        assert rtl[k].read_table() == ref[k].read_table()
        assert rtl[k].registers() == ref[k].registers()

    # START through the global window: both decoders start in the same cycle.
    for d in rtl + ref:
        d.configure(None, autostart=False)
    for step in range(8):
        xs = [streams[0][step], streams[1][step]]
        for k in (0, 1):
            _write_inputs(rtl[k], xs[k])
            _write_inputs(ref[k], xs[k])
        assert bus.write(GLOBAL_BASE + 0x008, 0b11) == OKAY
        status = bus.read(GLOBAL_BASE + 0x00C)[0]
        assert status >> 16 == 0b11                       # both busy
        assert bus.write(GLOBAL_BASE + 0x008, 0b01) == SLVERR
        bus.wait_idle()
        assert bus.read(GLOBAL_BASE + 0x00C)[0] == 0b11   # both irq lines, none busy
        for k in (0, 1):
            ref[k].write("CTRL", ref[k]._ctrl | 1)
            assert rtl[k].result() == ref[k].result()
            assert _cycles_regs(rtl[k]) == _cycles_regs(ref[k])
    assert [d.read_table() for d in rtl] == [d.read_table() for d in ref]


def _done_cycles(bus, K):
    """Run until no decoder is busy; the cycle (from now) at which each decoder's irq
    line last rose, or None."""
    dut = bus.dut

    async def tb(ctx):
        rose = [None] * K
        prev = ctx.get(dut.irqs)
        t = 0
        while ctx.get(dut.busy):
            await bus._tick(ctx)
            t += 1
            now = ctx.get(dut.irqs)
            for k in range(K):
                if (now >> k) & 1 and not (prev >> k) & 1:
                    rose[k] = t
            prev = now
        return rose

    return bus._run(tb)


SHAPES = [PA, PB, PA, PA, PB]
LEARN = [LA, LB, LB, LA, LA]


@pytest.mark.parametrize("shared", [True, pytest.param(False, marks=pytest.mark.slow)])
def test_decoders_sharing_engines_match_golden_models(shared):
    """Five decoders of two shapes: with shared_engine, decoders 0, 2, 3 share one
    engine and 1, 4 another. Each decoder against its golden model decode by decode,
    then all five started together through START: results, CYCLES, tables and the
    order in which the engines serve them."""
    cop = Coprocessor(decoders=SHAPES, learning=LEARN, shared_engine=shared)
    assert cop.engine_groups == (((0, 2, 3), (1, 4)) if shared else tuple((k,) for k in range(5)))
    bus = AmaranthBus(PA, dut=cop)
    K = len(SHAPES)
    rtl = [ArmDecoderDriver(bus, p, base=decoder_base(k)) for k, p in enumerate(SHAPES)]
    ref = [ArmDecoderDriver(ArmDecoderModel(p, learning=lp), p) for p, lp in zip(SHAPES, LEARN)]
    for d in rtl + ref:
        d.configure(None)
    rng = random.Random(11)
    streams = [list(cluster_stream(p, rng, 60, centres=3 + k % 3)) for k, p in enumerate(SHAPES)]
    for step in range(20):
        for k in range(K):
            x = streams[k][step]
            assert rtl[k].decode(x) == ref[k].decode(x), (k, step)
            assert _cycles_regs(rtl[k]) == _cycles_regs(ref[k]), (k, step)

    for d in rtl + ref:
        d.configure(None, autostart=False)
    events = {"created": 0, "pruned": 0, "full": 0}
    for step in range(20, 60):
        for k in range(K):
            _write_inputs(rtl[k], streams[k][step])
            _write_inputs(ref[k], streams[k][step])
        assert bus.write(GLOBAL_BASE + 0x008, 0b11111) == OKAY
        if step == 20 and shared:
            # The third decoder of an engine is still waiting: busy, and a second
            # start of it is refused.
            assert bus.read(GLOBAL_BASE + 0x00C)[0] >> 16 & 0b01000
            assert bus.write(GLOBAL_BASE + 0x008, 0b01000) == SLVERR
            bus.wait_idle()
        else:
            done = _done_cycles(bus, K)
            assert all(t is not None for t in done), done
        cycles = []
        for k in range(K):
            ref[k].write("CTRL", ref[k]._ctrl | 1)
            want = ref[k].result()
            assert rtl[k].result() == want, (k, step)
            assert _cycles_regs(rtl[k]) == _cycles_regs(ref[k]), (k, step)
            cycles.append(ref[k].read("CYCLES"))
            events["created"] += want.created is not None
            events["pruned"] += want.pruned is not None
            events["full"] += want.full
        if step == 20 and shared:
            continue
        if shared:
            # One engine per shape, lowest decoder first: each decoder's DONE comes at
            # least its own CYCLES after the previous one's in its group.
            for group in cop.engine_groups:
                for a, b in zip(group, group[1:]):
                    assert done[b] - done[a] >= cycles[b], (step, group, done, cycles)
        else:
            # Independent engines: decoders of one shape started together end within
            # the difference of their own decodes.
            assert abs(done[2] - done[0]) <= abs(cycles[2] - cycles[0]) + 1, (done, cycles)
    assert events["created"] and events["pruned"] and events["full"], events
    for k in range(K):
        assert rtl[k].read_table() == ref[k].read_table(), k
        assert rtl[k].registers() == ref[k].registers(), k

    # CTRL.CLEAR of two decoders of one engine: both end empty, H back to 0.
    for k in (2, 3):
        rtl[k].clear()
        ref[k].clear()
    for k in range(K):
        assert rtl[k].read_table() == ref[k].read_table(), k
        # a clear keeps the registers, RESULT too (on a shared engine, not the count
        # of the engine's last decode, which was another decoder's)
        assert rtl[k].read("RESULT") == ref[k].read("RESULT"), k
        x = streams[k][0]
        _write_inputs(rtl[k], x)
        _write_inputs(ref[k], x)
    assert bus.write(GLOBAL_BASE + 0x008, 0b11111) == OKAY
    bus.wait_idle()
    for k in range(K):
        ref[k].write("CTRL", ref[k]._ctrl | 1)
        assert rtl[k].result() == ref[k].result(), k
        assert _cycles_regs(rtl[k]) == _cycles_regs(ref[k]), k


def test_the_global_window_and_unmapped_windows():
    bus = AmaranthBus(PA, dut=Coprocessor(decoders=[PA, PA, PB]))
    assert bus.read(GLOBAL_BASE) == (COPRO_ID, OKAY)
    assert bus.read(GLOBAL_BASE + 0x004) == (3 | (12 << 8), OKAY)
    assert bus.read(GLOBAL_BASE + 0x008) == (0, OKAY)
    for addr in (decoder_base(3), decoder_base(14) + 0x10, GLOBAL_BASE + 0x010,
                 GLOBAL_BASE + 0x002):
        assert bus.read(addr) == (0, SLVERR)
        assert bus.write(addr, 1) == SLVERR
    for off in (0x000, 0x004, 0x00C):
        assert bus.write(GLOBAL_BASE + off, 0) == SLVERR
    assert bus.write(GLOBAL_BASE + 0x008, 1, strb=0b0001) == SLVERR
    assert bus.read(decoder_base(2) + 0x004)[0] == 8 | (3 << 16) | (2 << 24)   # CONFIG0
    assert bus.read(GLOBAL_BASE + 0x00C) == (0, OKAY)


def test_coprocessor_parameters_are_checked():
    from hdl.contract.errors import MbaError
    with pytest.raises(TypeError):
        Coprocessor(decoders=PA)
    with pytest.raises(TypeError):
        Coprocessor(decoders=[PA, 3])
    with pytest.raises(MbaError, match="1 to 15 decoders"):
        Coprocessor(decoders=[PA] * 16)
    with pytest.raises(TypeError):
        Coprocessor(decoders=[PA, PA], learning=[LA])
    with pytest.raises(TypeError, match=r"^shared_engine must be True or False, not 1$"):
        Coprocessor(shared_engine=1)
    assert len(Coprocessor().decoders) == 5
    assert Coprocessor().shared_engine is True
    assert Coprocessor().engine_groups == ((0, 1, 2, 3, 4),)
    assert Coprocessor(shared_engine=False).engine_groups == ((0,), (1,), (2,), (3,), (4,))


# ------------------------------------------------------------------ the UART board top
class SimStream:
    """A byte stream to a :class:`BridgeTop` in Amaranth's simulator: bytes written are
    sent on ``rx`` when a read asks for reply bytes from ``tx``; a read returns fewer
    than it asks once ``tx`` has been quiet for ``quiet_bits`` bit times."""

    def __init__(self, top, divisor, quiet_bits=200):
        self.top, self.d = top, divisor
        self.quiet = quiet_bits * divisor
        self.sim = Simulator(top)
        self.sim.add_clock(1e-8)
        self._job = None
        self._pending = bytearray()
        self.sim.add_testbench(self._bridge, background=True)

    async def _bridge(self, ctx):
        while True:
            if self._job is None:
                await ctx.tick()
                continue
            self._result = await self._job(ctx)
            self._job = None

    def _run(self, job):
        self._job = job
        while self._job is not None:
            self.sim.advance()
        return self._result

    def write(self, data):
        self._pending += data

    def read(self, n):
        out, self._pending = bytes(self._pending), bytearray()
        d, top = self.d, self.top

        async def job(ctx):
            for byte in out:
                for bit in [0] + [(byte >> i) & 1 for i in range(8)] + [1]:
                    ctx.set(top.rx, bit)
                    await ctx.tick().repeat(d)
            got = bytearray()
            while len(got) < n:
                waited = 0
                while ctx.get(top.tx):
                    await ctx.tick()
                    waited += 1
                    if waited == self.quiet:
                        return bytes(got)
                await ctx.tick().repeat(d + d // 2)
                byte = 0
                for i in range(8):
                    byte |= ctx.get(top.tx) << i
                    await ctx.tick().repeat(d)
                got.append(byte)
            return bytes(got)

        return self._run(job)


def test_a_host_drives_the_coprocessor_over_the_uart_bridge():
    top = BridgeTop(divisor=4, decoders=[PA, PB], learning=[LA, LB], leds=4)
    bus = SerialBus(SimStream(top, 4))
    assert bus.read(GLOBAL_BASE) == (COPRO_ID, OKAY)
    assert bus.read(GLOBAL_BASE + 0x100) == (0, SLVERR)
    rtl = ArmDecoderDriver(bus, PB, base=decoder_base(1))
    ref = ArmDecoderDriver(ArmDecoderModel(PB, learning=LB), PB)
    for d in (rtl, ref):
        d.configure(None)
    rng = random.Random(3)
    for x in cluster_stream(PB, rng, 6):
        assert rtl.decode(x) == ref.decode(x)
    assert rtl.read("CYCLES") == ref.read("CYCLES")
    assert rtl.read_table() == ref.read_table()


# ------------------------------------------------------------------ build plans and CLI
@pytest.mark.parametrize("platform,part,clock", [("xc2v2000", "xc2v2000ff896-4", "clk50"),
                                                 ("atlys", "xc6slx45csg324-3", "clk100")])
def test_the_build_plan_holds_the_expected_files(platform, part, clock, tmp_path, capsys):
    out = tmp_path / platform
    assert main(["build", "--platform", platform, "--out", str(out), "--decoders", "2",
                 "--neurons", "32"]) == 0
    assert "build plan of 2 decoders" in capsys.readouterr().out
    names = {p.name for p in out.iterdir()}
    assert {"mba_top.v", "mba_top.ucf", "mba_top.xst", "mba_top.prj",
            "build_mba_top.sh"} <= names
    xst = (out / "mba_top.xst").read_text()
    assert f"-p {part}" in xst and "-top mba_top" in xst
    ucf = (out / "mba_top.ucf").read_text()
    for port in (f"{clock}_0", "uart_0__rx", "uart_0__tx", "led_0", "led_3"):
        assert re.search(rf'NET "{port}__io" LOC=\w+;', ucf), port
    assert "TIMESPEC" in ucf
    script = (out / "build_mba_top.sh").read_text()
    assert all(tool in script for tool in ("XST", "NGDBUILD", "MAP", "PAR", "BITGEN"))
    verilog = (out / "mba_top.v").read_text()
    assert "module mba_top" in verilog and verilog.count("module ") > 10


@pytest.mark.parametrize("argv,message", [
    (["build", "--platform", "zedboard", "--out", "{tmp}/x"], "unknown platform 'zedboard'"),
    (["synth", "--top", "cpu"], "unknown top 'cpu'"),
    (["synth", "--top", "coprocessor", "--decoders", "15", "--dims", "8"],
     "cannot fit the xc2v2000: it needs at least 75 RAMB16, the device has 56"),
    (["synth", "--neurons", "1024", "--lanes", "16", "--dims", "8", "--width", "16"],
     "cannot fit the xc2v2000: it needs at least 112 RAMB16"),
    (["build", "--platform", "xc2v2000", "--out", "{tmp}/x", "--decoders", "15",
      "--dims", "8"], "cannot fit the xc2v2000"),
    (["synth", "--top", "coprocessor", "--decoders", "0"], "--decoders must be between 1 and 15"),
    (["synth", "--decoders", "2"], "--decoders applies to --top coprocessor only"),
    (["verilog", "--top", "coprocessor", "--lanes", "3", "-o", "{tmp}/x.v"],
     "lanes must be a power of two"),
])
def test_cli_errors_are_one_clear_line(argv, message, tmp_path, capsys):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("mba: error: ") and message in err, err
    assert not (tmp_path / "x").exists() and not (tmp_path / "x.v").exists()


def test_the_hard_block_floor_counts_one_engine_per_shape():
    from hdl.flow.synth import hard_block_floor
    big = DecoderParams(dims=8)                       # 162-bit words: 5 RAMB16 each
    assert hard_block_floor([big] * 8) == (64, 40)
    assert hard_block_floor([big] * 8, shared_engine=True) == (8, 40)
    assert hard_block_floor([big, PA, PB, PA], shared_engine=True) == (8 + 2 + 3, 5)


def test_verilog_of_the_coprocessor(tmp_path, capsys):
    path = tmp_path / "cop.v"
    assert main(["verilog", "--top", "coprocessor", "--decoders", "2", "--neurons", "32",
                 "-o", str(path)]) == 0
    text = path.read_text()
    assert "module mba_coprocessor" in text
    for port in ("s_axil__awaddr", "s_axil__rdata", "irq", "irqs", "busy"):
        assert re.search(rf"\b(input|output)\b[^;]*\b{port}\b", text), port


def test_large_tables_are_marked_for_block_ram():
    big = decoder_verilog(DecoderParams(neurons=BLOCK_RAM_FROM, lanes=8))
    small = decoder_verilog(DecoderParams(neurons=BLOCK_RAM_FROM // 2))
    assert big.count('ram_style = "block"') == 8
    assert 'ram_style' not in small


# ------------------------------------------------------------------ the synthesis estimate
def _netlist(cells, ports):
    """A yosys-style JSON netlist of ``cells``: name -> (type, {port: (dir, [bits])})."""
    mod = {"ports": {n: {"direction": d, "bits": b} for n, (d, b) in ports.items()},
           "cells": {}, "netnames": {}}
    for name, (ctype, conns) in cells.items():
        mod["cells"][name] = {"type": ctype,
                              "port_directions": {p: d for p, (d, _) in conns.items()},
                              "connections": {p: b for p, (d, b) in conns.items()}}
    return {"modules": {"top": mod}}


def test_the_lut_level_counter():
    # FD(2) -> LUT4(3) -> MUXCY(4) -> LUT2(5) -> MULT18X18(6) -> LUT3(7) -> FD
    # and a LUT-RAM read: FD(2) -> RAM64X1S address -> O(8) -> LUT1(9) -> out port.
    cells = {
        "ff0": ("FDRE", {"C": ("input", [1]), "D": ("input", [7]), "Q": ("output", [2])}),
        "l4": ("LUT4", {"I0": ("input", [2]), "I1": ("input", [2]), "I2": ("input", [2]),
                        "I3": ("input", [2]), "O": ("output", [3])}),
        "cy": ("MUXCY", {"CI": ("input", [3]), "DI": ("input", [2]), "S": ("input", [3]),
                         "O": ("output", [4])}),
        "l2": ("LUT2", {"I0": ("input", [4]), "I1": ("input", [2]), "O": ("output", [5])}),
        "mul": ("MULT18X18", {"A": ("input", [5]), "B": ("input", [2]), "P": ("output", [6])}),
        "l3": ("LUT3", {"I0": ("input", [6]), "I1": ("input", [2]), "I2": ("input", [2]),
                        "O": ("output", [7])}),
        "ram": ("RAM64X1S", {"A0": ("input", [2]), "D": ("input", [5]), "WE": ("input", [3]),
                             "WCLK": ("input", [1]), "O": ("output", [8])}),
        "l1": ("LUT1", {"I0": ("input", [8]), "O": ("output", [9])}),
    }
    net = _netlist(cells, {"clk": ("input", [1]), "q": ("output", [9])})
    levels, path = lut_levels(net, "top")
    assert levels == 3
    assert path == ["FDRE 2", "LUT4", "MUXCY", "LUT2", "MULT18X18", "LUT3", "FDRE ff0"]
    loop = _netlist({"a": ("LUT1", {"I0": ("input", [3]), "O": ("output", [2])}),
                     "b": ("LUT1", {"I0": ("input", [2]), "O": ("output", [3])})},
                    {"q": ("output", [3])})
    from hdl.contract.errors import MbaError
    with pytest.raises(MbaError, match="combinational loop"):
        lut_levels(loop, "top")


@pytest.mark.slow
def test_the_default_coprocessor_against_the_goal(tmp_path):
    """One synthesis of the default coprocessor (five decoders, N = 128, n = 2)."""
    rep = synthesise(coprocessor_verilog(), "mba_coprocessor")
    json.dumps(rep)                                   # the report is JSON-ready
    assert not rep.fits()
    assert rep["mult18x18"] == 2                      # n multipliers of the one shared engine
    # The neuron memory is in block RAM: two RAMB16_S36_S36 per decoder, and the LUT
    # RAM holds only the active lists (far fewer bits than the tables).
    assert rep["cells"].get("RAMB16_S36_S36") == 10 == rep["ramb16"]
    depth = {"RAM16X1S": 16, "RAM32X1S": 32, "RAM64X1S": 64, "RAM128X1S": 128}
    lutram_bits = sum(depth[k] * v for k, v in rep["cells"].items() if k in depth)
    table_bits = 5 * 128 * DecoderParams().word_bits
    assert 0 < lutram_bits < table_bits / 4
    assert rep["lut_levels"] <= GOAL["lut_levels"]
    assert rep["muxf"] == 0 and rep["carry"] > 0
    # The LUT goal (25%: 5,376) is the guard too: the figure in docs/fpga.md (5,368
    # LUTs with the collision gate) is 8 below it.
    goal = rep.goal()
    assert all(met for _, _, met in goal.values()), goal
    assert rep["luts"] <= int(GOAL["lut_fraction"] * XC2V2000["luts"]) == 5376
