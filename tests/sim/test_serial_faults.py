"""Faults on the line to the board (``docs/serial.md``, the fault table): the closed loop
over the board top's UART bridge on Icarus through a faulty line, one scenario per
fault kind on one simulated board (:mod:`sim.cosim.fault_job`); and ``mba run --backend
serial --port socket://...`` through the fault proxy in front of a simulated board on a
pseudo-terminal. Each run
recovers with the golden model's decoder digest, or stops with one error line; after
each, every register and table word of the board equals the golden models' that had
the accesses the host believes done (wrong writes: 0). ``make test`` runs one scenario
of each ending (the cut line on the simulated board, which stops, and mixed byte faults
through the socket, which recover); ``-m slow`` runs them all (``docs/serial.md``, the
fault table)."""

import json

import pytest

from firmware.declaration import paper_declaration
from sim.cosim.fault_job import run_fault_job
from sim.loop import agent_config, agent_shapes
from sim.run import run
from tests.support.terminal import terminal_lines

SEED, STEPS, DIVISOR = 3, 6, 4
#: Decoders of 8 neurons: the audit reads every table word over the line.
CONFIG = "[learning]\nneurons = 8\n"
#: name -> (line faults, the host's bit rate over the board's, how it must end)
SCENARIOS = {
    "drop": ({"rate": 0.004, "kinds": ["drop"], "seed": 1}, 1.0, "recovered"),
    "flip": ({"rate": 0.004, "kinds": ["flip"], "seed": 2}, 1.0, "recovered"),
    "dup": ({"rate": 0.004, "kinds": ["dup"], "seed": 3}, 1.0, "recovered"),
    "insert": ({"rate": 0.004, "kinds": ["insert"], "seed": 4}, 1.0, "recovered"),
    "delay": ({"delay_every": 25}, 1.0, "recovered"),
    "baud_2.5%": ({}, 1.025, "recovered"),
    "baud_25%": ({}, 1.25, "stopped"),
    "cut": ({"cut_after": 1000}, 1.0, "stopped"),
}


#: Scenarios run with ``-m slow`` only (``make test`` runs the cut, which stops; the byte
#: faults that recover run through the socket below).
SLOW_SCENARIOS = {"drop", "flip", "dup", "insert", "delay", "baud_2.5%", "baud_25%"}


def _records(tmp_path_factory, names):
    tmp = tmp_path_factory.mktemp("faults")
    return run_fault_job(tmp, {n: SCENARIOS[n] for n in names}, steps=STEPS,
                         divisor=DIVISOR, seed=SEED, config_text=CONFIG)


@pytest.fixture(scope="module")
def records(tmp_path_factory):
    return _records(tmp_path_factory, [n for n in SCENARIOS if n not in SLOW_SCENARIOS])


@pytest.fixture(scope="module")
def slow_records(tmp_path_factory):
    return _records(tmp_path_factory, sorted(SLOW_SCENARIOS))


def _model_digest(tmp_path_factory, steps):
    """The golden model's decoder digest of the runs here, ``steps`` steps."""
    tmp = tmp_path_factory.mktemp("model")
    (tmp / "agent.toml").write_text(CONFIG)
    return run("two_rooms", "model", seed=SEED, steps=steps, config=tmp / "agent.toml",
               out_dir=tmp / "run", progress=False)["decoder_trace_sha256"]


@pytest.fixture(scope="module")
def model_digest(tmp_path_factory):
    return _model_digest(tmp_path_factory, STEPS)


def fault_row(name, r):
    """One row of the fault table (``docs/serial.md``, "Faults"), from a record."""
    link, done = r["link"], r["faults_done"]
    injected = {k: done["to_board"][k] + done["to_host"][k] for k in done["to_board"]}
    wrong = "0" if r["audit"]["ok"] else r["audit"]["problem"]
    return (f"{name}: {r['ended']}" + (f" ({r['error']})" if r["ended"] == "stopped" else "")
            + f"; faults {', '.join(f'{k} {v}' for k, v in injected.items() if v) or '-'}"
            + f", replies held {done['delayed']}; retries {link['retries']} ("
            f"{link['timeouts']} no reply, {link['naks']} NAK, {link['bad_replies']} bad "
            f"reply, {link['stale']} stale); wrong writes: {wrong}")


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow)
                                  if n in SLOW_SCENARIOS else n for n in SCENARIOS])
def test_a_faulty_line_recovers_or_stops_and_writes_nothing_wrong(name, model_digest,
                                                                  request):
    """Recovered: the model's digest, every access answered once; stopped: one line
    that says what was lost. Either way the audit finds the board as the host
    believes it."""
    faults, _, ending = SCENARIOS[name]
    r = request.getfixturevalue("slow_records" if name in SLOW_SCENARIOS
                                else "records")[name]
    print(fault_row(name, r))
    assert r["ended"] == ending, r
    assert r["audit"]["ok"], r["audit"]
    if ending == "recovered":
        assert r["digest"] == model_digest
    else:
        assert "\n" not in r["error"] and "Traceback" not in r["error"]
    done = sum(r["faults_done"]["to_board"].values()) + sum(r["faults_done"]["to_host"].values())
    if faults.get("rate"):
        assert done >= 3 and r["link"]["retries"] >= 1, r        # the faults did happen
    if faults.get("delay_every"):
        assert r["faults_done"]["delayed"] >= 1 and r["link"]["stale"] >= 1, r


def test_the_cut_line_says_what_was_lost(records):
    cut = records["cut"]["error"]
    assert "the serial line failed during frame" in cut and "the line was cut" in cut, cut


@pytest.mark.slow
def test_the_baud_mismatch_says_nothing_answers(slow_records):
    error = slow_records["baud_25%"]["error"]
    assert "no MBA coprocessor answers" in error
    assert "no good reply during frame 0 (the session's opening frame) in 8 tries" in error


# ------------------------------------------------------------------ the pty board
#: Seconds of silence after which the host sends a frame again here: a simulated
#: board on a machine busy with other work takes seconds for a long frame (each
#: genuine timeout costs this much).
PTY_TIMEOUT_S = 10.0
#: name -> (line faults, the board's bit rate over the host's, how it must end, the
#: host's timeout): the fault proxy between pyserial's socket:// and the simulated
#: board's pty; the byte faults mixed (each alone is the cocotb path's, above)
PTY_SCENARIOS = {
    "lossy": ({"rate": 0.004, "seed": 11}, 1.0, "recovered", PTY_TIMEOUT_S),
    "delay": ({"delay_every": 1000}, 1.0, "recovered", PTY_TIMEOUT_S),
    "baud": ({}, 1.25, "stopped", 1.0),
    "cut": ({"cut_after": 1000}, 1.0, "stopped", PTY_TIMEOUT_S),
}
PTY_STEPS = 5


@pytest.fixture(scope="module")
def pty_board(tmp_path_factory):
    """The pty of a simulated board of the test's agent, the agent's config file, its
    shapes, the board's history (:func:`sim.cosim.faults.history`: the board lives
    from scenario to scenario) and its status file."""
    import os
    if not hasattr(os, "openpty"):
        pytest.skip("no pseudo-terminals")
    from sim.cosim.board import simulated_board
    tmp = tmp_path_factory.mktemp("pty")
    config = tmp / "agent.toml"
    config.write_text(CONFIG)
    shapes = agent_shapes(agent_config(None, config), paper_declaration())
    status = tmp / "board-status.json"
    with simulated_board(shapes, build_root=tmp / "build", divisor=DIVISOR,
                         status_file=status) as port:
        yield port, config, shapes, [], status


@pytest.fixture(scope="module")
def pty_model_digest(tmp_path_factory):
    return _model_digest(tmp_path_factory, PTY_STEPS)


#: Run with ``-m slow`` only (``make test``: the mixed byte faults).
SLOW_PTY_SCENARIOS = {"delay", "baud", "cut"}


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow)
                                  if n in SLOW_PTY_SCENARIOS else n for n in PTY_SCENARIOS])
def test_mba_run_over_a_faulty_socket_recovers_or_stops(name, pty_board, pty_model_digest,
                                                        tmp_path, monkeypatch, capsys):
    """``mba run --backend serial --port socket://...`` through the fault proxy: the
    model's digest (with the retries in the summary's ``link``), or one error line; then
    the audit over a clean connection to the pty."""
    import sim.run
    from hdl.contract.bridge import SerialBus
    from sim.cli import main
    from sim.cosim.faults import FaultProxy, LineFaults, audit, history
    port, config, shapes, past, _ = pty_board
    faults, ratio, ending, timeout = PTY_SCENARIOS[name]
    journal, buses = [], []

    def recording(stream):
        buses.append(SerialBus(stream, journal=journal, first_seq=0))
        return buses[-1]

    monkeypatch.setattr(sim.run, "SerialBus", recording)
    monkeypatch.setattr(sim.run, "REPLY_TIMEOUT_S", timeout)
    out = tmp_path / "out"
    with FaultProxy(port, LineFaults.from_dict(faults), delay_s=timeout + 0.5,
                    baud_ratio=ratio) as url:
        rc = main(["run", "--scenario", "two_rooms", "--backend", "serial", "--port", url,
                   "--seed", str(SEED), "--steps", str(PTY_STEPS), "--config", str(config),
                   "--out", str(out)])
    captured = capsys.readouterr()
    print(name, captured.err.strip())
    if ending == "recovered":
        assert rc == 0, captured.err
        summary = json.loads((out / "summary.json").read_text())
        print(summary["link"])
        assert summary["decoder_trace_sha256"] == pty_model_digest
        assert summary["link"]["retries"] >= 1, summary["link"]    # the faults did happen
    else:
        assert rc == 2
        # one error line, the progress bar erased before it
        errors = terminal_lines(captured.err)
        assert len(errors) == 1 and "Traceback" not in captured.err, captured.err
        assert errors[0].startswith(f"mba: error: serial port {url} at 115200 baud: ")
    import serial
    clean = serial.serial_for_url(port, timeout=0.5)
    try:
        while clean.read(4096):            # late replies
            pass
        clean.timeout = 10                 # the audit's frames are long
        audited = []
        verdict = audit(SerialBus(clean, first_seq=0x80, journal=audited), shapes,
                        past + journal, buses[0].in_doubt)
    finally:
        clean.close()
    past[:] = past + history(journal, buses[0].in_doubt, verdict, audited)
    assert verdict["ok"], verdict


def _board_status(path, *, after=0, within_s=300.0):
    """The simulated board's status once it has waited for the host more than
    ``after`` times (it writes the file each time it starts to wait)."""
    import time
    deadline = time.monotonic() + within_s
    while time.monotonic() < deadline:
        try:
            status = json.loads(path.read_text())
        except FileNotFoundError:
            status = {"waits": 0}
        if status["waits"] > after:
            return status
        time.sleep(0.05)
    raise AssertionError(f"the simulated board did not wait for the host in {within_s:g} s")


def test_the_simulated_board_runs_the_bridges_timeout(pty_board):
    """Half a frame, the host quiet until the board waits for it again, then the rest:
    the simulated board keeps its clock running while the bridge holds a partial frame,
    so the bridge's timeout drops it (only then is the bridge idle and the board waits)
    and the rest is skipped up to the next flag. The first reply after it is the reply
    to the good frame sent next. (A board that stood still while the UART was quiet
    would never wait again, or would let the two halves make a frame and answer it
    first.)"""
    import serial

    from hdl.contract.bridge import (FRAME_TIMEOUT_BITS, FrameDecoder, encode_frame,
                                     request_payload)
    from sim.cosim.runner import CLOCK_NS
    port, status_file = pty_board[0], pty_board[4]
    line = encode_frame(request_payload(0x33, [("r", 0xF000)]))
    with serial.serial_for_url(port, timeout=0.5) as s:
        while s.read(4096):
            pass
        before = _board_status(status_file)
        s.write(line[:4])
        dropped = _board_status(status_file, after=before["waits"])
        bit_ns = DIVISOR * CLOCK_NS
        assert dropped["sim_ns"] - before["sim_ns"] >= FRAME_TIMEOUT_BITS * bit_ns, \
            (before, dropped)
        s.write(line[4:])
        s.write(encode_frame(bytes([0x44])))
        s.timeout = PTY_TIMEOUT_S
        dec, got = FrameDecoder(), []
        while not got:
            byte = s.read(1)
            assert byte, "no reply to a good frame"
            got = dec.feed(byte)
        assert got[0][0] == 0x44 ^ 0xFF, got
