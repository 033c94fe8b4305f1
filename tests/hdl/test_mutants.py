"""The suites can fail: a catalogue of deliberately broken RTL (mutants), one or more per
block of Fig. 4 and the bus, each killed by the check the catalogue names.

A mutant is an exact text replacement in one RTL module's source (it must match once),
applied while the design is elaborated. Killers:

``rtl``     the directed cases and a seeded random stream (``tests.support.decoder_cases``)
            on the RTL in Amaranth's simulator, in lockstep with the golden model
``busy``    a write to each writable register during a decode (SLVERR, nothing changes)
``formal``  the AXI4-Lite slave's properties (``hdl.formal``), proven by SymbiYosys
``decoder-formal``  the decoder's properties (``DecoderProperties``: the exact cycle
            count, RESULT.COUNT, H, the active list), bounded model check with boolector
``cocotb``  the directed cases and a random stream on the Verilog under Icarus
``bridge``  the UART bridge's directed cases on its frame logic in Amaranth's simulator
            (``tests.support.bridge_bench.CASES``: what reaches the bus, what goes back)
``uart``    the UART's bit-level cases in Amaranth's simulator (``UART_CASES``)
``bridge-formal``  the bridge's properties (``BridgeProperties``), proven by k-induction
``uart-formal``  the UART's properties: the glitch proof, then the transmitter's timing
            and the loopback to depth 44
``reset-formal``  the board reset's properties (``BoardResetProperties``), proven by
            k-induction on the built shape (16 cycles, a 2^20-cycle debounce)
``collision-formal``  the neuron table's collision properties (``CollisionProperties``
            on a decoder and a two-decoder coprocessor), bounded from reset so that a
            kill is a reachable collision
``busy-proof``, ``count-proof``, ``reset-proof``  the decoder's proofs by ABC's pdr
            on the smallest table (``tests/hdl/test_proofs.py``): DecoderProperties'
            ``busy`` group and BusyWriteProperties; its ``count`` group;
            ResetProperties
``block``   the block tests of the mutant's module (``tests/hdl/test_blocks.py``): the
            block alone against the golden model's function for it

A mutant may name several killers (a tuple): each must kill it. ``make test`` runs the
mutants whose killers fail within seconds; the rest (``SLOW_MUTANTS``) run with
``pytest -m slow tests/hdl/test_mutants.py``.

``docs/verification.md`` lists the catalogue with its killers.
"""

import contextlib
import inspect
import random
from pathlib import Path

import pytest

from hdl.rtl import (active_list, board, bridge, bus, centre_update, control, decoder_state,
                     distance, memory, neuron_unit, normaliser, pruning, registers, scan,
                     table_port, threshold_update, uart, update_walk)
from hdl.contract.errors import MbaError
from hdl.contract.model import ArmDecoderModel, SLVERR
from hdl.contract.params import DecoderParams, LearningParams
from hdl.contract.regmap import register_map
from hdl.formal import (AxiLiteSlaveProperties, BridgeProperties, DecoderProperties,
                        BoardResetProperties, BusyWriteProperties, CollisionProperties,
                        ResetProperties,
                        CoprocessorCollisionProperties, UartLoopbackProperties,
                        UartRxGlitchProperties, UartTxProperties, check)
from sim.cosim.amaranth_backend import AmaranthBus
from firmware.driver import ArmDecoderDriver
from tests.support.decoder_cases import DIRECTED, random_stream
from tests.support.bridge_bench import UART_CASES, run_cases
from tests.support.lockstep import Lockstep

import test_blocks as blocks
# The formal harnesses' shapes: N 4 (the bounded checks) and N 2 (the decoder's proofs
# and the collision checks).
from test_formal import SMALL as FORMAL_PARAMS, TINY as FORMAL_TINY

PARAMS = DecoderParams(neurons=16, dims=2, lanes=2)
COCOTB = Path(__file__).resolve().parents[2] / "cocotb_tests"

#: name -> (block, module, old text, new text, killer or killers)
MUTANTS = {
    "normaliser_adds_offset": ("normaliser", normaliser,
        "self.mul_a[i].eq(self.raw[i] - self.offset[i])",
        "self.mul_a[i].eq(self.raw[i] + self.offset[i])", ("rtl", "block")),
    "normaliser_negative_saturates_high": ("normaliser", normaliser,
        "Mux(neg, 0, Mux(over, top, v[:self.width]))",
        "Mux(neg, top, Mux(over, top, v[:self.width]))", ("rtl", "block")),
    "distance_drops_sign_count": ("distance", distance,
        "self.d.eq(terms[0] + sum(signs[1:], signs[0].as_unsigned()))",
        "self.d.eq(terms[0])", ("rtl", "block")),
    "distance_sign_from_wrong_bit": ("distance", distance,
        "sign = diff[cw]", "sign = diff[cw - 1]", ("rtl", "block")),
    "match_ignores_valid": ("neuron unit (match test)", scan,
        "self.active.eq(word.valid & (dist.d < word.t))",
        "self.active.eq(dist.d < word.t)", ("rtl", "block")),
    "match_less_or_equal": ("neuron unit (match test)", scan,
        "self.active.eq(word.valid & (dist.d < word.t))",
        "self.active.eq(word.valid & (dist.d <= word.t))", ("rtl", "block")),
    "centre_moves_away": ("centre update", centre_update,
        "m.d.comb += v.eq(c + step)", "m.d.comb += v.eq(c - step)", ("rtl", "block")),
    "centre_step_one_cycle_late": ("centre update (pipeline)", centre_update,
        'c = delay(m, self.c[i], self.latency, f"c{i}")',
        'c = delay(m, self.c[i], self.latency + 1, f"c{i}")', ("rtl", "block")),
    "pruned_word_kept": ("neuron unit (pruned word zero)", update_walk,
        "m.d.sync += wr_word.eq(Mux(w_pruned, 0, new))", "m.d.sync += wr_word.eq(new)",
        ("rtl", "block")),
    "pr_never_holds": ("threshold update", threshold_update,
        "pr_floor.eq(Mux(self.pr_hold, self.pr, self.pr_min))", "pr_floor.eq(self.pr_min)",
        ("rtl", "block")),
    "decay_floor_off_by_one": ("threshold update (decay)", threshold_update,
        "diff.eq(x - floor_value),", "diff.eq(x - floor_value - 1),", ("cocotb", "block")),
    "prune_compare_inverted": ("pruning", pruning,
        "self.prune.eq(nxt > self.candidate_pr)", "self.prune.eq(nxt < self.candidate_pr)",
        ("rtl", "block")),
    "lfsr_wrong_feedback": ("pruning (LFSR)", pruning,
        "nxt.eq((state >> 1) ^ Mux(state[0], LFSR_TAPS, 0))",
        "nxt.eq((state >> 1) ^ Mux(state[0], LFSR_TAPS ^ 0x0100, 0))", ("cocotb", "block")),
    "victim_largest_pr": ("neuron unit (pruning victim)", scan,
        "with m.If(any_act & (~cand_found | (cand_key < cand_pr))):",
        "with m.If(any_act & (~cand_found | (cand_key > cand_pr))):", ("rtl", "block")),
    "nearest_is_farthest": ("neuron unit (nearest neuron)", scan,
        "with m.If(any_vld & (~near_found | (near_key < near_d))):",
        "with m.If(any_vld & (~near_found | (near_key > near_d))):", ("rtl", "block")),
    "create_writes_every_bank": ("memory write-back", neuron_unit,
        "self.wr_en[l].eq(create & (free_lane_bits == l))",
        "self.wr_en[l].eq(create)", ("rtl", "block")),
    "create_keeps_high_water_mark": ("high-water mark", neuron_unit,
        "self.rows_new.eq(rows + 1)", "self.rows_new.eq(rows)", ("rtl", "block")),
    "table_read_a_cycle_early": ("memory unit (read latency)", memory,
        "m.d.sync += out.eq(q_a)", "m.d.comb += out.eq(q_a)", "block"),
    "walk_takes_an_item_twice": ("neuron unit (active lists)", scan,
        "m.d.sync += lpos[l].eq(lpos[l] + 1)", "m.d.sync += lpos[l].eq(lpos[l])", "block"),
    "update_word_valid_a_cycle_early": ("neuron unit (update read)", update_walk,
        'x_valid = delay(m, rd_valid, READ_LATENCY, "read_valid")',
        'x_valid = delay(m, rd_valid, READ_LATENCY - 1, "read_valid")', "block"),
    "bus_store_misses_high_water_mark": ("high-water mark", table_port,
        "with m.Elif(commit & shadow.valid & (table_row >= rows)):",
        "with m.Elif(commit & shadow.valid & (table_row > rows)):", "rtl"),
    "clear_stops_a_row_early": ("control FSM", control,
        "clear_last.eq(k == D - 1)", "clear_last.eq(k == D - 2)", ("rtl", "block")),
    "update_walk_one_cycle_long": ("control FSM", control,
        "last.eq(self.updates + (UPDATE_LATENCY - 2))",
        "last.eq(self.updates + (UPDATE_LATENCY - 1))", ("rtl", "block")),
    "cycle_count_from_zero": ("control FSM", control,
        "m.d.sync += [phase.eq(Phase.NORM), k.eq(0), count.eq(1)]",
        "m.d.sync += [phase.eq(Phase.NORM), k.eq(0), count.eq(0)]", ("rtl", "block")),
    "writes_while_busy_accepted": ("register file (bus response)", registers,
        "may_write.eq(bus.write & ~self.busy & (bus.wstrb == 0b1111))",
        "may_write.eq(bus.write & (bus.wstrb == 0b1111))", ("busy", "busy-proof")),
    "partial_strobe_write_carried_out": ("register file (write enable)", registers,
        "may_write.eq(bus.write & ~self.busy & (bus.wstrb == 0b1111))",
        "may_write.eq(bus.write & ~self.busy)", "rtl"),
    "read_only_writable": ("register file (bus response)", registers,
        "wr_ok.eq(low_ok & C(writable, 1 << fb).bit_select(widx, 1)),",
        "wr_ok.eq(low_ok & C(mapped, 1 << fb).bit_select(widx, 1)),", "rtl"),
    "table_index_unchecked": ("register file (bus response)", registers,
        "with m.If(ok) if ok is not None else contextlib.nullcontext():",
        "with contextlib.nullcontext():", "rtl"),
    "table_index_refused_with_okay": ("register file (bus response)", registers,
        "wr_err.eq(~(wr_ok & may_write) | refused.any())",
        "wr_err.eq(~(wr_ok & may_write))",
        "rtl"),
    "decodes_survive_a_reset": ("register file (DECODES)", decoder_state,
        "decodes = Signal(32)", "decodes = Signal(32, reset_less=True)", "reset-proof"),
    "count_misses_the_last_cycle": ("register file (RESULT)", decoder_state,
        "with m.If(mine & ~eng.clearing):\n            m.d.sync += count.eq(eng.count_next)",
        "with m.If(mine & ~eng.clearing & ~eng.finish):\n"
        "            m.d.sync += count.eq(eng.count_next)",
        ("decoder-formal", "count-proof")),
    "created_row_not_counted": ("high-water mark", table_port,
        "m.d.sync += rows.eq(self.rows_new)", "m.d.sync += rows.eq(self.rows_new - 1)",
        "decoder-formal"),
    "active_past_count_not_none": ("active list", active_list,
        "act_hi = Mux((kword << 1) + 1 < self.count, data[1], INDEX_NONE)",
        "act_hi = Mux((kword << 1) + 1 <= self.count, data[1], INDEX_NONE)",
        "decoder-formal"),
    "update_walk_one_cycle_short": ("control FSM", control,
        "last.eq(self.updates + (UPDATE_LATENCY - 2))",
        "last.eq(self.updates + (UPDATE_LATENCY - 3))", ("decoder-formal", "block")),
    "axi_response_always_okay": ("AXI4-Lite slave (response code)", bus,
        "m.d.sync += [resp.eq(Mux(reg.err, SLVERR, OKAY)), rdata.eq(reg.rdata)]",
        "m.d.sync += [resp.eq(OKAY), rdata.eq(reg.rdata)]", "formal"),
    "axi_writes_always_win": ("AXI4-Lite slave (arbitration)", bus,
        "with m.If(write_waiting & ~(axi.arvalid & read_first)):",
        "with m.If(write_waiting):", "formal"),
    "bridge_crc_check_skipped": ("UART bridge (CRC check)", bridge,
        "good = sized & ~self.over & crc.match_detected",
        "good = sized & ~self.over", "bridge"),
    "bridge_crc_check_skipped_formal": ("UART bridge (CRC check)", bridge,
        "good = sized & ~self.over & crc.match_detected",
        "good = sized & ~self.over", "bridge-formal"),
    "bridge_sequence_check_off": ("UART bridge (sequence check)", bridge,
        "self.fresh.eq(~self.have_last | (self.seq != self.last_seq))",
        "self.fresh.eq(1)", "bridge"),
    "bridge_timeout_never_fires": ("UART bridge (frame timeout)", bridge,
        "with m.Elif(partial & (self.quiet == self.timeout)):",
        "with m.Elif(partial & (self.quiet == self.timeout) & 0):", "bridge-formal"),
    "bridge_lost_byte_not_resynchronised": ("UART bridge (resynchronisation)", bridge,
        "m.d.sync += self.opened.eq(0)          # a byte lost: skip to the next flag",
        "m.d.sync += self.opened.eq(self.opened)", "bridge-formal"),
    "bridge_escape_not_undone": ("UART bridge (unstuffing)", bridge,
        "value = byte ^ Mux(self.esc, ESC_XOR, 0)", "value = byte", "bridge"),
    "bridge_reply_not_stuffed": ("UART bridge (stuffing)", bridge,
        "with m.If((cur == FLAG) | (cur == ESC)):", "with m.If(0):", "bridge"),
    "bridge_read_data_bytes_swapped": ("UART bridge (read entry)", bridge,
        "entry.eq(Cat(axi.rdata, axi.rresp, C(0, 6)))",
        "entry.eq(Cat(axi.rdata[8:16], axi.rdata[:8], axi.rdata[16:], axi.rresp, C(0, 6)))",
        "bridge"),
    "uart_start_bit_not_rechecked": ("UART (receiver)", uart,
        "with m.Elif(line):                  # high again at mid-bit: a glitch",
        "with m.Elif(0):", "uart-formal"),
    "uart_stop_bit_not_checked": ("UART (receiver)", uart,
        "m.d.comb += [self.valid.eq(line), self.data.eq(shift)]",
        "m.d.comb += [self.valid.eq(1), self.data.eq(shift)]", "uart"),
    "uart_stop_bit_sent_low": ("UART (transmitter)", uart,
        "frame.eq(Cat(C(0, 1), self.data, C(1, 1)))",
        "frame.eq(Cat(C(0, 1), self.data, C(0, 1)))", "uart-formal"),
    "reset_released_a_cycle_early": ("board reset", board,
        "m.d.comb += self.rst.eq(count < self.cycles)",
        "m.d.comb += self.rst.eq(count < self.cycles - 1)", "reset-formal"),
    "reset_ignores_the_pll_lock": ("board reset", board,
        "with m.If(button.pressed | ~locked):", "with m.If(button.pressed):", "reset-formal"),
    "button_debounced_a_cycle_short": ("board reset (debouncer)", board,
        "with m.Elif(count == self.cycles - 1):", "with m.Elif(count == self.cycles - 2):",
        "reset-formal"),
    "port_b_loads_a_written_word": ("memory unit (collisions)", memory,
        "b_load.eq(b_free)]", "b_load.eq(1)]", ("collision-formal", "block")),
    "port_a_misses_the_other_ports_write": ("memory unit (collisions)", memory,
        "a_free = ~(self.a_wr_en[b] | self.wr_at_rd[b])",
        "a_free = ~self.a_wr_en[b]", ("collision-formal", "block")),
    "engine_sees_collisions_only_in_clear": ("memory unit (collisions)", neuron_unit,
        "self.wr_at_rd[l].eq(self.wr_en[l] & (self.wr_addr[l] == self.rd_addr[l]))",
        "self.wr_at_rd[l].eq(self.wr_en[l] & (phase == Phase.CLEAR))",
        ("collision-formal", "block")),
}


@contextlib.contextmanager
def mutated(monkeypatch, module, old, new):
    """``module``'s classes and functions as its source with ``old`` replaced by ``new``."""
    src = inspect.getsource(module)
    assert src.count(old) == 1, f"the mutant's text must occur once in {module.__name__}"
    ns = {"__name__": module.__name__, "__package__": module.__package__,
          "__file__": module.__file__}
    exec(compile(src.replace(old, new), module.__file__, "exec"), ns)
    with monkeypatch.context() as mp:
        for name, obj in list(vars(module).items()):
            if inspect.isclass(obj) and obj.__module__ == module.__name__:
                for attr, value in vars(ns[name]).items():
                    # Methods with a zero-argument super() belong to the new class: the
                    # mutants change elaborate and helpers, never a constructor.
                    if inspect.isfunction(value) and "__class__" not in value.__code__.co_freevars:
                        mp.setattr(obj, attr, value)
            elif inspect.isfunction(obj) and obj.__module__ == module.__name__:
                mp.setattr(module, name, ns[name])
        yield


def _first_line(exc):
    return (str(exc).splitlines() or [type(exc).__name__])[0][:120]


def kill_rtl(monkeypatch, module, old, new):
    for name, case in DIRECTED.items():
        with mutated(monkeypatch, module, old, new):
            rtl = AmaranthBus(PARAMS)
        ls = Lockstep.with_model(PARAMS, {"rtl": rtl})
        ls.configure(LearningParams())
        try:
            case(ls)
        except AssertionError as exc:
            return f"directed case {name}: {_first_line(exc)}"
    with mutated(monkeypatch, module, old, new):
        rtl = AmaranthBus(PARAMS)
    ls = Lockstep.with_model(PARAMS, {"rtl": rtl})
    try:
        random_stream(ls, random.Random(5), 200)
    except AssertionError as exc:
        return f"random stream: {_first_line(exc)}"
    return None


def kill_busy(monkeypatch, module, old, new):
    params = DecoderParams(neurons=64, dims=2)
    rm = register_map(params)
    with mutated(monkeypatch, module, old, new):
        rtl = AmaranthBus(params)
    model = ArmDecoderModel(params)
    for bus_ in (rtl, model):
        ArmDecoderDriver(bus_, params).configure(LearningParams(), autostart=False)
        for reg, v in (("TABLE_INDEX", params.neurons - 1), ("TABLE_VALID", 1),
                       ("TABLE_CTRL", 1), ("CTRL", 1)):
            bus_.write(rm.addr(reg), v)
    if rtl.write(rm.addr("T_MIN"), 0x5A) != SLVERR:
        return "a T_MIN write during a decode got OKAY"
    rtl.wait_idle()
    if rtl.read(rm.addr("T_MIN")) != model.read(rm.addr("T_MIN")):
        return "a T_MIN write during a decode changed T_MIN"
    return None


def kill_formal(monkeypatch, module, old, new, tmp_path):
    with mutated(monkeypatch, module, old, new):
        try:
            check(AxiLiteSlaveProperties(), "prove", depth=24, workdir=tmp_path)
        except MbaError as exc:
            failed = [line for line in str(exc).splitlines() if "failed assertion" in line]
            return f"AXI4-Lite properties: {failed[0].split('summary:')[-1].strip()}"
    return None


def kill_decoder_formal(monkeypatch, module, old, new, tmp_path):
    """Depth 36: the clear after reset, a create and an update (the unmutated RTL
    passes depth 44 in ``tests/hdl/test_formal.py``)."""
    with mutated(monkeypatch, module, old, new):
        try:
            check(DecoderProperties(FORMAL_PARAMS), "bmc", depth=36, workdir=tmp_path,
                  solver="boolector")
        except MbaError as exc:
            failed = [line for line in str(exc).splitlines() if "failed assertion" in line]
            return f"decoder properties: {failed[0].split('summary:')[-1].strip()}"
    return None


def kill_cocotb(monkeypatch, module, old, new, tmp_path):
    from hdl.flow.verilog import write_verilog
    from sim.cosim import runner
    with mutated(monkeypatch, module, old, new):
        built = runner.build(PARAMS, "icarus", build_root=tmp_path,
                             verilog_fn=lambda path: write_verilog(path, PARAMS))
    try:
        runner.run(built, "tb_decoder", test_dir=COCOTB,
                   testcase=["test_directed_cases", "test_random_streams"],
                   extra_env={"MBA_RANDOM_STEPS": "150"})
    except SystemExit as exc:   # cocotb's runner exits with 1 when a test failed
        return "cocotb directed cases on Icarus" if exc.code == 1 else None
    return None


def kill_bridge(monkeypatch, module, old, new):
    with mutated(monkeypatch, module, old, new):
        failed = run_cases()
    return None if failed is None else f"bridge case {failed[0]}: {failed[1]}"


def kill_uart(monkeypatch, module, old, new):
    with mutated(monkeypatch, module, old, new):
        failed = run_cases(UART_CASES, bench=lambda: None)
    return None if failed is None else f"UART case {failed[0]}: {failed[1]}"


def _first_failed(harnesses, tmp_path, solver="boolector"):
    """The first of ``harnesses`` (name, harness, mode, depth) whose check fails, with
    its failed assertion's place (with ``solver="pdr"``, ABC's counterexample frame:
    SymbiYosys's replay of it into a trace fails on this version, a witness signal
    mismatch); None if all pass. A pdr run that ends without a counterexample raises."""
    for k, (name, harness, mode, depth) in enumerate(harnesses):
        try:
            check(harness, mode, depth=depth, workdir=tmp_path / str(k), solver=solver)
        except MbaError as exc:
            lines = str(exc).splitlines()
            if solver == "pdr":
                if "(abc pdr) returned FAIL" not in str(exc):
                    raise                    # no counterexample: not a kill
                frame = [line.split("engine_0:")[-1].strip() for line in lines
                         if "asserted in frame" in line]
                return f"{name} (pdr): {frame[0] if frame else 'a counterexample'}"
            failed = [line for line in lines if "failed assertion" in line]
            where = failed[0].split("summary:")[-1].strip() if failed else "no proof"
            return f"{name} ({mode}, depth {depth}): {where}"
    return None


def kill_bridge_formal(monkeypatch, module, old, new, tmp_path):
    with mutated(monkeypatch, module, old, new):
        return _first_failed([("bridge properties", BridgeProperties(), "prove", 8)],
                             tmp_path)


def kill_uart_formal(monkeypatch, module, old, new, tmp_path):
    with mutated(monkeypatch, module, old, new):
        return _first_failed([
            ("glitch properties", UartRxGlitchProperties(divisor=6), "prove", 12),
            ("transmitter properties", UartTxProperties(divisor=4), "bmc", 44),
            ("loopback properties", UartLoopbackProperties(divisor=4), "bmc", 44)], tmp_path)


#: The decoder's proofs (tests/hdl/test_proofs.py) that kill a mutant, by killer.
DECODER_PROOFS = {
    "busy-proof": lambda p: [("busy properties", DecoderProperties(p, properties={"busy"})),
                             ("busy write properties", BusyWriteProperties(p))],
    "count-proof": lambda p: [("count properties", DecoderProperties(p, properties={"count"}))],
    "reset-proof": lambda p: [("reset properties", ResetProperties(p))],
}


def kill_decoder_proof(killer):
    """A killer that runs the decoder proofs of ``killer`` with ABC's pdr on the smallest
    table: the first that fails (pdr's counterexample), or None."""
    def kill(monkeypatch, module, old, new, tmp_path):
        with mutated(monkeypatch, module, old, new):
            return _first_failed([(name, harness, "prove", 1) for name, harness
                                  in DECODER_PROOFS[killer](FORMAL_TINY)], tmp_path,
                                 solver="pdr")
    return kill


def kill_reset_formal(monkeypatch, module, old, new, tmp_path):
    with mutated(monkeypatch, module, old, new):
        return _first_failed([("reset properties", BoardResetProperties(
            cycles=16, debounce_cycles=1 << 20), "prove", 4)], tmp_path)


#: The block tests of each module (``tests/hdl/test_blocks.py``), for the killer ``block``:
#: (test, its arguments), the first shape's tests first.
SHAPES = list(blocks.SHAPES.values())
BLOCK_TESTS = {
    normaliser: [(blocks.test_normaliser, (8,))],
    distance: [(blocks.test_manhattan_distance, (3, 10))],
    centre_update: [(blocks.test_centre_update, (p, 1)) for p in SHAPES],
    threshold_update: [(blocks.test_threshold_update, (17,))],
    pruning: [(blocks.test_pruning_unit, ())],
    memory: [(blocks.test_memory_unit, (p, False)) for p in SHAPES],
    control: [(blocks.test_control_unit, (p,)) for p in SHAPES],
    scan: [(test, args) for p in SHAPES for test, args in (
        (blocks.test_match_test, (p,)), (blocks.test_scan_trackers, (p, 0)),
        (blocks.test_active_lists_and_update_walk, (p, 0)))],
    update_walk: [(test, args) for p in SHAPES for test, args in (
        (blocks.test_active_lists_and_update_walk, (p, 0)), (blocks.test_update_read, (p,)),
        (blocks.test_write_back, (p,)))],
    neuron_unit: [(test, (p,)) for p in SHAPES
                  for test in (blocks.test_decision, blocks.test_memory_ports)],
}


def kill_collision_formal(monkeypatch, module, old, new, tmp_path):
    """Bounded checks from reset, so that a kill is a reachable collision (a trace),
    not a failed induction step."""
    with mutated(monkeypatch, module, old, new):
        return _first_failed([
            ("collision properties", CollisionProperties(FORMAL_TINY), "bmc", 16),
            ("coprocessor collision properties",
             CoprocessorCollisionProperties([FORMAL_TINY, FORMAL_TINY]), "bmc", 12)], tmp_path)


def kill_block(monkeypatch, module, old, new):
    for test, args in BLOCK_TESTS[module]:
        with mutated(monkeypatch, module, old, new):
            try:
                test(*args)
            except AssertionError as exc:
                return f"{test.__name__}: {_first_line(exc)}"
    return None


KILLERS = {
    "rtl": lambda mp, mod, old, new, tmp: kill_rtl(mp, mod, old, new),
    "busy": lambda mp, mod, old, new, tmp: kill_busy(mp, mod, old, new),
    "formal": kill_formal, "decoder-formal": kill_decoder_formal, "cocotb": kill_cocotb,
    "block": lambda mp, mod, old, new, tmp: kill_block(mp, mod, old, new),
    "bridge": lambda mp, mod, old, new, tmp: kill_bridge(mp, mod, old, new),
    "uart": lambda mp, mod, old, new, tmp: kill_uart(mp, mod, old, new),
    "bridge-formal": kill_bridge_formal, "uart-formal": kill_uart_formal,
    "reset-formal": kill_reset_formal, "collision-formal": kill_collision_formal,
    **{name: kill_decoder_proof(name) for name in DECODER_PROOFS},
}


#: Mutants whose killers run for more than ~15 s before they fail (the lockstep's long
#: streams, the decoder's bounded checks): with ``-m slow``, outside ``make test``.
SLOW_MUTANTS = {
    "normaliser_adds_offset", "normaliser_negative_saturates_high",
    "distance_sign_from_wrong_bit", "match_ignores_valid", "lfsr_wrong_feedback",
    "nearest_is_farthest", "clear_stops_a_row_early", "partial_strobe_write_carried_out",
    "read_only_writable", "table_index_unchecked", "table_index_refused_with_okay",
    "count_misses_the_last_cycle", "created_row_not_counted", "active_past_count_not_none",
    "update_walk_one_cycle_short",
}


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n in SLOW_MUTANTS
                                  else n for n in MUTANTS])
def test_mutant_is_killed(name, monkeypatch, tmp_path):
    block, module, old, new, killers = MUTANTS[name]
    verdicts = []
    for killer in (killers,) if isinstance(killers, str) else killers:
        verdict = KILLERS[killer](monkeypatch, module, old, new, tmp_path)
        assert verdict, f"mutant {name} of the {block} survived its killer ({killer})"
        verdicts.append(f"{killer}: {verdict}")
    print(f"{name}: killed by {'; '.join(verdicts)}")


def test_the_unmutated_rtl_passes_the_killers(monkeypatch, tmp_path):
    """The killers fail only on a mutant: a replacement that changes nothing survives."""
    same = "with m.If(k == last):"
    assert kill_rtl(monkeypatch, control, same, same) is None
    same = "may_write.eq(bus.write & ~self.busy"
    assert kill_busy(monkeypatch, registers, same, same) is None
    same = "read_first = Signal()"
    assert kill_formal(monkeypatch, bus, same, same, tmp_path) is None
    same = "value = byte ^ Mux(self.esc, ESC_XOR, 0)"
    assert kill_bridge(monkeypatch, bridge, same, same) is None
    assert kill_bridge_formal(monkeypatch, bridge, same, same, tmp_path / "bridge") is None
    same = "m.d.comb += self.rst.eq(count < self.cycles)"
    assert kill_reset_formal(monkeypatch, board, same, same, tmp_path / "reset") is None
    same = "m.d.comb += [self.valid.eq(line), self.data.eq(shift)]"
    assert kill_uart(monkeypatch, uart, same, same) is None
    assert kill_uart_formal(monkeypatch, uart, same, same, tmp_path / "uart") is None
    for module in BLOCK_TESTS:
        assert kill_block(monkeypatch, module, "__all__ = [", "__all__ = [") is None


@pytest.mark.slow
def test_the_unmutated_rtl_passes_the_collision_killer(monkeypatch, tmp_path):
    """Its bounded checks (~25 s) hold on the unmutated RTL: implied in ``make test`` by the
    k-induction proofs of the same harnesses on the same shapes (``test_formal.py``)."""
    same = "b_load.eq(b_free)]"
    assert kill_collision_formal(monkeypatch, memory, same, same, tmp_path) is None


def test_catalogue_covers_every_block():
    blocks = {b.split(" (")[0] for b, *_ in MUTANTS.values()}
    assert {"normaliser", "distance", "neuron unit", "centre update", "threshold update",
            "pruning", "memory write-back", "high-water mark", "control FSM",
            "register file", "AXI4-Lite slave", "UART bridge", "UART",
            "board reset"} <= blocks
    assert len(MUTANTS) >= 20
    named = {k for *_, ks in MUTANTS.values() for k in ((ks,) if isinstance(ks, str) else ks)}
    assert named == set(KILLERS)
