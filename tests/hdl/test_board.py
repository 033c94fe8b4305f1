"""The board's clock and reset (``hdl/rtl/board.py``): the reset and its debounced
button in Amaranth's simulator against a naive model of what ``docs/fpga.md`` says they
do, on pin traces with bounces; the PLL's dividers; the clock options' errors.
(``tests/hdl/test_formal.py`` proves the reset's properties; ``tests/hdl/test_ecp5.py``
builds the PLL into a bitstream.)"""

import random

import pytest
from amaranth.sim import Simulator

from hdl.contract.errors import MbaError
from sim.cli import main
from hdl.rtl.board import BoardReset, pll_dividers

CYCLES, DEBOUNCE = 16, 8


def reference(locked, button, *, cycles=CYCLES, debounce=DEBOUNCE):
    """What the reset does, cycle by cycle, from the pins' traces: each pin seen two
    cycles late (0 before), the button taken once it has held a level ``debounce``
    cycles, the reset held while unlocked or pressed and ``cycles`` cycles after."""
    def seen(pin, t):
        return pin[t - 2] if t >= 2 else 0

    pressed, run, since, out = 0, 0, 0, []
    for t in range(len(locked)):
        out.append(int(since < cycles))
        level = seen(button, t)
        request = pressed or not seen(locked, t)
        run = run + 1 if level != pressed else 0
        if run == debounce:
            pressed, run = level, 0
        since = 0 if request else min(since + 1, cycles)
    return out


def simulate(locked, button, *, cycles=CYCLES, debounce=DEBOUNCE):
    dut = BoardReset(cycles=cycles, debounce_cycles=debounce)
    out = []

    async def bench(ctx):
        for lk, bt in zip(locked, button):
            ctx.set(dut.locked, lk)
            ctx.set(dut.button, bt)
            out.append(ctx.get(dut.rst))
            await ctx.tick()

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.run()
    return out


def bouncy(rng, length):
    """A pin that bounces: runs of random length, most shorter than the debounce."""
    trace, level = [], 0
    while len(trace) < length:
        run = rng.choice([1, 2, 3, DEBOUNCE - 1, DEBOUNCE, DEBOUNCE + 1, 3 * DEBOUNCE])
        trace += [level] * run
        level ^= 1
    return trace[:length]


def test_the_reset_is_held_after_configuration_then_released():
    n = 40
    rst = simulate([1] * n, [0] * n)
    assert rst == reference([1] * n, [0] * n)
    assert rst == [1] * (CYCLES + 2) + [0] * (n - CYCLES - 2)


@pytest.mark.parametrize("seed", range(6))
def test_the_reset_follows_lock_and_a_bouncing_button_as_the_model_says(seed):
    rng = random.Random(seed)
    n = 600
    locked = [int(rng.random() > 0.01) for _ in range(n)]
    button = bouncy(rng, n)
    rst = simulate(locked, button)
    assert rst == reference(locked, button)
    assert 0 in rst and 1 in rst[CYCLES + 2:]


def test_a_bounce_shorter_than_the_debounce_never_resets():
    n = 200
    button = [0] * 40 + ([1] * (DEBOUNCE - 1) + [0] * 2) * 10 + [0] * 200
    rst = simulate([1] * n, button[:n])
    assert rst[CYCLES + 2:] == [0] * (n - CYCLES - 2)
    button = [0] * 40 + [1] * DEBOUNCE + [0] * 200
    rst = simulate([1] * n, button[:n])
    assert rst[CYCLES + 2:40 + 2 + DEBOUNCE + 1] == [0] * (40 + DEBOUNCE + 1 - CYCLES)
    assert rst[40 + 2 + DEBOUNCE + 1] == 1


@pytest.mark.parametrize("mhz,dividers", [(100, (1, 4, 6)), (50, (1, 2, 12)),
                                          (125, (1, 5, 5)), (90, (5, 18, 7))])
def test_the_pll_dividers_make_the_clock_exactly_within_the_ecp5_ranges(mhz, dividers):
    clki, clkfb, clkop = pll_dividers(25_000_000, mhz * 1_000_000)
    assert (clki, clkfb, clkop) == dividers
    assert 25e6 / clki * clkfb == mhz * 1e6
    assert 400 <= mhz * clkop <= 800 and 3.125 <= 25 / clki <= 400


def test_a_clock_the_pll_cannot_make_is_an_error():
    with pytest.raises(MbaError, match="cannot make 0.1 MHz from 25 MHz exactly"):
        pll_dividers(25_000_000, 100_000)


@pytest.mark.parametrize("argv,message", [
    (["--platform", "ulx3s", "--clock-mhz", "0.5"], "--clock-mhz must be 1..400 (MHz), not 0.5"),
    (["--platform", "ulx3s", "--clock-mhz", "99.99"],
     "the ECP5 PLL cannot make 99.99 MHz from 25 MHz exactly"),
    (["--platform", "xc2v2000", "--clock-mhz", "100"],
     "runs on its 50 MHz oscillator: a PLL clock is for the ECP5 boards"),
])
def test_bad_clock_options_are_one_line_and_write_nothing(argv, message, tmp_path, capsys):
    out = tmp_path / "board"
    assert main(["build", *argv, "--out", str(out), "--neurons", "16"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err
    assert not out.exists()


def test_a_build_that_misses_the_design_clock_is_one_line_with_its_fmax(tmp_path):
    """The line nextpnr writes when the PLL clock is not met (as in a real 100 MHz
    build's log) becomes one error that names Fmax, the clock and the seed."""
    from hdl.flow.build import _timing_failure
    tim = tmp_path / "mba_top.tim"
    tim.write_text("Info: Max frequency for clock '$glbnet$clock_reset.clk': 81.23 MHz "
                   "(FAIL at 100.00 MHz)\n\nERROR: Max frequency for clock "
                   "'$glbnet$clock_reset.clk': 81.23 MHz (FAIL at 100.00 MHz)\n")
    with pytest.raises(MbaError, match=r"^the ulx3s build did not meet timing: Fmax 81.23 "
                       r"MHz for the 100 MHz design clock \(nextpnr seed 3\); choose a "
                       r"lower --clock-mhz$"):
        _timing_failure(tim, "ulx3s", 100, 3)
    tim.write_text("Info: Max frequency for clock '$glbnet$clock_reset.clk': 104.20 MHz "
                   "(PASS at 100.00 MHz)\n")
    assert _timing_failure(tim, "ulx3s", 100, 3) is None
