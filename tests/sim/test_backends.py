"""The firmware runs unchanged on every backend: the golden model and the Amaranth RTL
give the same closed-loop trace, step for step; one bus with several decoder windows
(a coprocessor) works like one bus per decoder; same seed, same trace."""

import numpy as np

from hdl.contract.model import ArmDecoderModel
from hdl.contract.regmap import WINDOW_BYTES
from firmware import Agent, AgentConfig, Coprocessor, MBA, save_checkpoint
from sim.world import World, load_scenario
from sim.cosim.backends import make_agent
from sim.loop import agent_shapes, run_episode

#: Near the box of Fig. 8(c), so that all five modules run within 40 steps.
NEAR_BOX = load_scenario("simple_workspace").with_changes(start=(400.0, 180.0), max_steps=40)
SMALL = AgentConfig().with_learning(neurons=16).with_seed(5)


def trace(agent, steps=None):
    world = World(NEAR_BOX, seed=0)
    res = run_episode(agent, world, record=True)
    return res


def test_model_and_amaranth_give_the_same_trace(tmp_path):
    ref = trace(make_agent("model", SMALL))
    rtl_agent = make_agent("amaranth", SMALL)
    rtl = trace(rtl_agent)
    assert len(ref.trace) == 40
    ran = {name for rec in ref.trace for name in rec.modules}
    assert ran == {d.name for d in MBA}
    assert rtl.trace == ref.trace
    assert rtl.metrics == ref.metrics
    # and the checkpoint (read back from the RTL's memory) is the model's
    model_agent = make_agent("model", SMALL)
    trace(model_agent)
    save_checkpoint(tmp_path / "m.npz", model_agent)
    save_checkpoint(tmp_path / "r.npz", rtl_agent)
    with np.load(tmp_path / "m.npz") as m, np.load(tmp_path / "r.npz") as r:
        for k in m.files:
            assert np.array_equal(m[k], r[k]), k


class WindowedBus:
    """A test coprocessor: several golden models behind one bus, 4 KiB apart."""

    def __init__(self, shapes, base=0x4000):
        self.base = base
        self.decoders = [ArmDecoderModel(p) for p in shapes]
        self.accesses = 0

    def _route(self, addr):
        k, off = divmod(addr - self.base, WINDOW_BYTES)
        return self.decoders[k], off

    def read(self, addr):
        self.accesses += 1
        d, off = self._route(addr)
        return d.read(off)

    def write(self, addr, data):
        self.accesses += 1
        d, off = self._route(addr)
        return d.write(off, data)

    def wait_idle(self):
        pass


def test_one_bus_with_decoder_windows():
    shapes = agent_shapes(SMALL)
    ref = trace(make_agent("model", SMALL))
    bus = WindowedBus(shapes)
    cop = trace(Agent(Coprocessor(bus, shapes, base=0x4000), SMALL))
    assert cop.trace == ref.trace and bus.accesses > 0
    bus2 = WindowedBus(shapes)
    bases = [0x4000 + k * WINDOW_BYTES for k in range(len(shapes))]
    assert trace(Agent(bus2, SMALL, bases=bases)).trace == ref.trace


def test_same_seed_same_trace_other_seed_other_trace():
    a = trace(make_agent("model", SMALL)).trace
    b = trace(make_agent("model", SMALL)).trace
    c = trace(make_agent("model", SMALL.with_seed(6))).trace
    assert a == b and a != c


def test_a_batch_one_by_one_equals_the_bus_calls():
    """run_ops on a bus without ``batch`` performs each operation in order; an unknown
    operation raises ValueError."""
    import pytest

    from hdl.contract.regmap import register_map
    from firmware.driver import run_ops

    m = ArmDecoderModel()
    rm = register_map(m.params)
    ops = [("w", rm.addr("T_MIN"), 7), ("wait",), ("r", rm.addr("T_MIN")),
           ("w", rm.addr("T_MIN"), 9, 0b0001), ("r", 0xFFC)]
    assert run_ops(m, ops) == [0, None, (7, 0), 2, (0, 2)]
    assert m.read(rm.addr("T_MIN")) == (7, 0)      # the strobed write got SLVERR
    with pytest.raises(ValueError, match="unknown bus operation"):
        run_ops(m, [("x", 0)])
