"""The ECP5 target (``docs/fpga.md``, sections 7-9): the ULX3S build plan, a real bitstream
and a real place and route of small shapes with the open tools, the report's fields,
and the options' errors. The default coprocessor's figures come from
``bench/fpga/pnr_ecp5.py`` (minutes a run)."""

import json
import re

import pytest

from sim.cli import main
from hdl.flow.cli import build_kinds
from hdl.contract.errors import MbaError
from hdl.contract.fileio import check_output_dir
from hdl.contract.params import DecoderParams
from hdl.rtl.memory import NeuronMemory
from hdl.flow.build import build_plan
from hdl.flow.verilog import coprocessor_verilog, decoder_verilog

SMALL = ["--neurons", "16"]


def test_every_neuron_table_bank_lets_collisions_be_undefined():
    # what makes the table portable to the DP16KD (hdl/rtl/memory.py), on every shape
    for p in (DecoderParams(), DecoderParams(neurons=16, lanes=4)):
        text = decoder_verilog(p)
        banks = re.findall(r"\(\* no_rw_check = 1 \*\)\n(?:  \(\* ram_style = \"block\" \*\)\n)?"
                           r"  reg \[\d+:0\] bank(\d+) ", text)
        assert sorted(map(int, banks)) == list(range(p.lanes))
    assert coprocessor_verilog().count("no_rw_check") == 5


def test_a_collision_probe_must_be_a_two_bit_signal():
    from amaranth import Signal
    with pytest.raises(TypeError, match="collision_probe must be a 2-bit Signal or None"):
        NeuronMemory(DecoderParams(neurons=16), collision_probe=Signal(1))


def test_the_ulx3s_plan_reads_the_verilog_and_pins_the_board(tmp_path):
    files = build_plan("ulx3s", tmp_path, decoders=[DecoderParams(neurons=16)])
    assert {"mba_top.v", "mba_top.ys", "mba_top.lpf", "build_mba_top.sh"} <= set(files)
    ys = (tmp_path / "mba_top.ys").read_text()
    assert "read_verilog  mba_top.v" in ys or "read_verilog mba_top.v" in ys
    assert "read_rtlil mba_top.il" not in ys
    assert "stat -json" in ys
    lpf = (tmp_path / "mba_top.lpf").read_text()
    for port, site in (("clk25_0__io", "G2"), ("uart_0__rx__io", "M1"),
                       ("uart_0__tx__io", "L4"), ("led_0__io", "B2"), ("led_7__io", "H3")):
        assert f'LOCATE COMP "{port}" SITE "{site}";' in lpf
    assert 'FREQUENCY PORT "clk25_0__io" 25000000' in lpf
    assert 'LOCATE COMP "button_fire_0__io" SITE "R1";' in lpf
    verilog = (tmp_path / "mba_top.v").read_text()
    # the default clock, 100 MHz: 25 / 1 * 4, a 600 MHz VCO
    assert "EHXPLLL" in verilog and "CLKI_DIV(32'd1)" in verilog and "CLKOP_DIV(32'd6)" in verilog
    script = (tmp_path / "build_mba_top.sh").read_text()
    assert ("--placer-heap-timingweight 40 --seed 1 --report mba_top.report.json" in script
            and "--85k" in script)


def test_a_small_coprocessor_builds_to_a_bitstream_that_meets_the_pll_clock(tmp_path, capsys):
    out = tmp_path / "board"
    # the default design clock, 100 MHz: the path of the default bitstream
    assert main(["build", "--platform", "ulx3s", "--out", str(out), "--decoders", "2",
                 *SMALL]) == 0
    said = capsys.readouterr().out
    assert "Fmax" in said and "program.sh" in said
    bit = (out / "mba_top.bit").read_bytes()
    assert bit.startswith(b"\xff\x00Part: LFE5U-85F-6CABGA381\x00")
    assert b"\xff\xff\xbd\xb3" in bit[:64]             # the ECP5 sync word
    assert len(bit) > 100_000
    tim = (out / "mba_top.tim").read_text()
    # the PLL's output, timed at the design clock the PLL makes from the oscillator
    assert re.search(r"Max frequency for clock .*clock_reset.clk.*: [\d.]+ MHz "
                     r"\(PASS at 100\.00 MHz\)", tim), tim[-2000:]
    rep = json.loads((out / "utilisation.json").read_text())
    assert rep["fmax_mhz"] >= 100 and rep["constraint_mhz"] == 100
    assert rep["cells"].get("EHXPLLL") == 1
    # per decoder 66-bit words on 18-bit DP16KD ports; the bridge's frame and reply buffers
    assert rep["ramb16"] == 2 * 4 + 2
    assert rep["mult18x18"] == 2                       # the shared engine's, one per input
    assert rep["cells"]["TRELLIS_FF"] == rep["ffs"] and rep["luts"] > 0
    assert rep["decoders"] == [DecoderParams(neurons=16).to_dict()] * 2
    assert "openFPGALoader --board ulx3s mba_top.bit" in (out / "program.sh").read_text()
    # a second build may write over this one's files, and over nothing else
    names = sorted(p.name for p in out.iterdir())
    check_output_dir(out, build_kinds(names), option="--out")
    for name in ("mba_top.bit", "mba_top.tim", "utilisation.json", "program.sh",
                 "mba_top.stat.json"):
        foreign = out / name
        foreign.write_text("a file of the user's\n")
        with pytest.raises(MbaError, match=f"--out .*{name}.*--force"):
            check_output_dir(out, build_kinds(names), option="--out")
        foreign.unlink()


@pytest.mark.slow
def test_synth_on_the_ulx3s_places_and_routes_with_the_xc2v_reports_fields(tmp_path, capsys):
    out = tmp_path / "pnr.json"
    assert main(["synth", "--platform", "ulx3s", *SMALL, "--json", str(out)]) == 0
    said = capsys.readouterr().out
    assert "Fmax" in said and "decodes/s" in said
    rep = json.loads(out.read_text())
    # the xc2v2000 estimate's resource fields, with the ECP5's cells behind them
    for key in ("top", "flow", "cells", "luts", "ffs", "carry", "mult18x18", "ramb16",
                "device", "use", "critical_path", "decoders"):
        assert key in rep
    assert rep["top"] == "arm_decoder" and rep["seed"] == 1 and rep["constraint_mhz"] == 100
    # the placer weighted for timing, as for the board's build
    assert "--placer-heap-timingweight 40 --freq 100 --seed 1" in rep["flow"]
    assert 10 < rep["fmax_mhz"] < 400
    cp = rep["critical_path"]
    assert cp["delay_ns"] == pytest.approx(1e3 / rep["fmax_mhz"], rel=0.1)
    assert cp["steps"][0]["type"] == "clk-to-q" and cp["steps"][-1]["type"] == "setup"
    assert 0 < rep["logic_levels"] < sum(s["type"] == "logic" for s in cp["steps"]) + 1
    (dec,) = rep["decode"]
    assert dec["cycles"] == 2 + 16 + 5 + 1 + 1 + 7      # NORM, SCAN, DECIDE, UPDATE
    assert dec["ns"] == pytest.approx(dec["cycles"] * 1e3 / rep["fmax_mhz"], abs=0.1)


@pytest.mark.parametrize("argv,message", [
    (["synth", "--platform", "ulx3s", "--widelut"], "--widelut and --netlist apply to "
                                                    "--platform xc2v2000 only"),
    (["synth", "--seed", "2"], "--freq, --seed and --time-limit apply to --platform ulx3s "
                               "only (place and route)"),
    (["synth", "--platform", "ulx3s", "--time-limit", "0"], "the nextpnr time limit must be a "
                                                            "number of minutes > 0, not 0.0"),
    (["synth", "--platform", "atlys"], "unknown platform 'atlys' for synth: choose one of "
                                       "xc2v2000, ulx3s"),
    (["synth", "--platform", "ulx3s", "--freq", "0"], "the clock constraint must be "
                                                      "1..1000 MHz, not 0.0"),
    (["synth", "--platform", "ulx3s", "--seed", "-1"], "seed must be an integer >= 0, not -1"),
])
def test_bad_place_and_route_options_are_one_line(argv, message, tmp_path, capsys):
    assert main(argv + SMALL) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"mba: error: {message}"]


def test_a_place_and_route_over_its_time_limit_is_stopped_with_one_line(tmp_path, capsys):
    # yosys runs (a few seconds for N = 16); nextpnr is stopped after 0.6 s, before it
    # has placed anything, and nothing is written
    out = tmp_path / "rep.json"
    assert main(["synth", "--platform", "ulx3s", "--time-limit", "0.01", "--json", str(out)]
                + SMALL) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["mba: error: nextpnr-ecp5 had not finished after 0.6 s and was stopped"]
    assert not out.exists()
