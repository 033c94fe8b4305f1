"""Hardware in the loop (``docs/serial.md``): the closed loop over the board top's UART
bridge, simulated on Icarus, in lockstep with the golden model; ``mba run --backend
serial`` against a simulated board on a pseudo-terminal (pyserial's own
``serial.Serial``), and its errors, each one line with nothing written."""

import json
import os
import re

import pytest

from sim.cli import main
from sim.cosim.board import simulated_board
from sim.loop import agent_shapes
from sim.run import run

SEED, STEPS, DIVISOR = 3, 30, 8
#: Bytes of a command and its reply on the line: a read is 3 + 5, a write 7 + 1.
LINE_BYTES = 8


def _model_run(out, steps):
    return run("two_rooms", "model", seed=SEED, steps=steps, out_dir=out, progress=False)


def _same_run(a, b, dir_a, dir_b):
    assert a["decoder_trace_sha256"] == b["decoder_trace_sha256"]
    assert a["decodes"] == b["decodes"] > a["steps"]
    for key in ("steps", "bumps", "path_length_cm", "final_goal_distance_cm", "categories"):
        assert a[key] == b[key], key
    assert (dir_a / "trace.csv").read_text() == (dir_b / "trace.csv").read_text()


def test_over_the_uart_bridge_in_lockstep_with_the_model(tmp_path):
    """The firmware drives the board top's RTL through SerialBus over cocotbext-uart's
    models on its pins: the same decoder trace and trajectory as on the golden model,
    learning on; and every access went over the line (at least a command and its reply
    of 10-bit characters, DIVISOR cycles a bit, per access)."""
    model = _model_run(tmp_path / "model", STEPS)
    uart = run("two_rooms", "icarus", seed=SEED, steps=STEPS, out_dir=tmp_path / "uart",
               progress=False, uart_divisor=DIVISOR, build_dir=tmp_path / "build")
    assert json.loads((tmp_path / "uart" / "summary.json").read_text()) == uart
    assert uart["uart_divisor"] == DIVISOR and uart["learning"] is True
    _same_run(model, uart, tmp_path / "model", tmp_path / "uart")
    assert uart["cycles_per_step"] >= uart["bus_accesses_per_step"] * LINE_BYTES * 10 * DIVISOR


# ------------------------------------------------------------------ a simulated board
@pytest.fixture(scope="module")
def board(tmp_path_factory):
    """The serial port of a simulated board of the paper's agent's decoders."""
    if not hasattr(os, "openpty"):
        pytest.skip("no pseudo-terminals")
    with simulated_board(agent_shapes(), build_root=tmp_path_factory.mktemp("board"),
                         divisor=DIVISOR) as port:
        yield port


def _serial_run(port, out, *extra):
    return main(["run", "--scenario", "two_rooms", "--backend", "serial", "--port", port,
                 "--seed", str(SEED), "--out", str(out), *extra])


@pytest.mark.slow
def test_mba_run_over_a_serial_port_is_the_model_run(board, tmp_path, capsys):
    """Twice on the same board, which nobody resets between runs: each run sets up what
    it uses, so both give the model's run."""
    steps = 10
    model = _model_run(tmp_path / "model", steps)
    for k in range(2):
        out = tmp_path / f"serial{k}"
        assert _serial_run(board, out, "--steps", str(steps)) == 0
        printed = capsys.readouterr().out
        assert f"{board} at 115200 baud" in printed
        summary = json.loads((out / "summary.json").read_text())
        assert summary["backend"] == "serial" and summary["port"] == board
        assert summary["baud"] == 115200 and "cycles_per_step" not in summary
        _same_run(model, summary, tmp_path / "model", out)


def _one_error_line(capsys, *words):
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("mba: error: "), err
    assert "Traceback" not in err
    for w in words:
        assert w in err, (w, err)
    return err


def test_a_board_of_other_decoder_shapes_is_refused(board, tmp_path, capsys):
    config = tmp_path / "small.toml"
    config.write_text("[learning]\nneurons = 64\n")
    out = tmp_path / "out"
    assert _serial_run(board, out, "--config", str(config)) == 2
    _one_error_line(capsys, f"serial port {board} at 115200 baud",
                    "decoder at 0x0 has another shape: neurons 128 (expected 64)")
    assert not out.exists()


def test_a_board_of_another_number_of_decoders_is_refused(board, tmp_path, capsys):
    out = tmp_path / "out"
    assert _serial_run(board, out, "--agent", "examples/corridor_following.toml") == 2
    _one_error_line(capsys, f"serial port {board}",
                    "CONFIG (0xF004) reads 5 decoders in 12-bit windows, expected 7")
    assert not out.exists()


# ------------------------------------------------------------------ no board at all
def test_a_port_that_does_not_exist(tmp_path, capsys):
    port, out = str(tmp_path / "ttyNONE"), tmp_path / "out"
    assert _serial_run(port, out) == 2
    _one_error_line(capsys, f"serial port {port}: cannot open it at 115200 baud")
    assert not out.exists()


#: What the host says when its session's opening frame gets no reply.
NO_BRIDGE = (r"no MBA coprocessor answers \(expected 0x4D424131 in its ID register "
             r"\(0xF000\)\): no good reply during frame \d+ \(the session's opening frame\) "
             r"in 8 tries \(8 x {}\); nothing was written")


@pytest.mark.skipif(not hasattr(os, "openpty"), reason="no pseudo-terminals")
def test_a_port_where_nothing_answers(tmp_path, capsys, monkeypatch):
    """A pseudo-terminal that nobody serves: a real tty, and silence. The host sent its
    session's opening frame (a sequence number alone) 8 times, and nothing else."""
    import tty

    import sim.run
    from hdl.contract.bridge import FrameDecoder
    monkeypatch.setattr(sim.run, "REPLY_TIMEOUT_S", 0.1)
    master, slave = os.openpty()
    try:
        tty.setraw(slave)
        port, out = os.ttyname(slave), tmp_path / "out"
        assert _serial_run(port, out) == 2
        err = _one_error_line(capsys, f"serial port {port} at 115200 baud")
        assert re.search(NO_BRIDGE.format("no reply"), err), err
        sent = FrameDecoder().feed(os.read(master, 4096))
        assert len(sent) == 8 and len(set(sent)) == 1 and len(sent[0]) == 1, sent
        assert not out.exists()
    finally:
        os.close(master)
        os.close(slave)


def test_an_echo_is_not_a_coprocessor(tmp_path, capsys):
    """pyserial's loop:// sends every byte back: the host's own frame, never a reply
    (whose sequence byte is inverted)."""
    out = tmp_path / "out"
    assert _serial_run("loop://", out, "--baud", "9600") == 2
    err = _one_error_line(capsys, "serial port loop:// at 9600 baud")
    assert re.search(NO_BRIDGE.format("echo"), err), err
    assert not out.exists()


@pytest.mark.parametrize("argv,words", [
    (["--backend", "serial"], "backend serial needs --port DEV"),
    (["--port", "loop://"], "--port and --baud apply to --backend serial only, not model"),
    (["--backend", "icarus", "--baud", "9600"], "apply to --backend serial only, not icarus"),
    (["--backend", "serial", "--port", "loop://", "--waves"], "a board writes no waves"),
    (["--backend", "serial", "--port", "loop://", "--baud", "0"], "--baud 0 is out of range"),
    (["--backend", "model", "--uart-divisor", "8"],
     "--uart-divisor simulates the board top: it applies to --backend icarus or verilator"),
    (["--backend", "icarus", "--uart-divisor", "11"],
     "a UART divisor of 11 makes a bit of 110 ns"),
    (["--backend", "icarus", "--uart-divisor", "3"], "the UART divisor must be an integer >= 4"),
])
def test_board_option_errors(argv, words, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", "--scenario", "two_rooms", "--steps", "2", "--out", str(out),
                 *argv]) == 2
    _one_error_line(capsys, words)
    if "serial" in argv:
        assert not out.exists()
