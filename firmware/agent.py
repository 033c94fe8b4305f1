"""The MBA assembled from declarations: one template and one ARM decoder per module.

::

    from firmware import Agent, Sensation, MBA
    agent = Agent(buses, config)              # one bus per module, or a Coprocessor
    agent.begin_episode()
    y = agent.step(sensation, root="safety_ensurance").y   # the world applies 5 * y

The agent knows the hardware only through :class:`~firmware.driver.ArmDecoderDriver`:
``buses`` is a list of register buses (one decoder each, in declaration order), a dict
by module name, a single bus with ``bases`` (decoder k's window at ``bases[k]``), or a
:class:`Coprocessor`. Which backend is behind a bus (golden model, Amaranth RTL,
cocotb) the agent never knows.

One step runs top-down from the root: the root template decodes, learns and chooses
its output; a composition's mixer then weighs its children, and only children with a
weight above 0 run (a module whose output does not reach the wheel neither decodes
nor learns in that step, and its trial restarts: a primitive's reward judges what its
action did, which it cannot when another module steered). The root's output is the
normalised wheel command y in [-1, 1]; the world applies phi += 5 y once (eq. 14;
docs/paper.md R30).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hdl.contract.regmap import COPRO_ID, GLOBAL_ADDR, WINDOW_BYTES
from hdl.contract.errors import MbaError
from .config import AgentConfig
from .driver import ArmDecoderDriver, BusError
from .declaration import Declaration, check_declarations, paper_declaration
from .template import CompositionTemplate, PrimitiveTemplate

__all__ = ["Agent", "Coprocessor", "open_coprocessor", "Decision", "check_declarations"]


class Coprocessor:
    """Several ARM decoders on one bus: decoder k's window at ``base + k * stride``.

    Parameters
    ----------
    bus
        A register bus (``read``, ``write``, ``wait_idle``).
    shapes : sequence of DecoderParams
        The shape of each decoder, in window order.
    base, stride : int
        Address of decoder 0 and the distance between windows (4 KiB).
    """

    def __init__(self, bus, shapes, *, base=0, stride=WINDOW_BYTES):
        self.bus = bus
        self.bases = [base + k * stride for k in range(len(shapes))]
        self.drivers = [ArmDecoderDriver(bus, p, base=b) for p, b in zip(shapes, self.bases)]

    def __len__(self):
        return len(self.drivers)


def open_coprocessor(bus, shapes):
    """The coprocessor that answers on ``bus`` (a board's, behind its UART bridge, say),
    checked against the decoder ``shapes`` an agent needs before anything is written.

    The global window must hold the coprocessor's ID and a CONFIG of
    ``len(shapes)`` decoders in 4 KiB windows; then each decoder's ID and shape
    (:class:`~firmware.driver.ArmDecoderDriver` reads them) must be the one in
    ``shapes``. Only reads.

    Returns
    -------
    Coprocessor
        Its decoder k at ``k * 0x1000``; pass it to :class:`Agent`.

    Raises
    ------
    MbaError
        One line: what was read, and what was expected.
    """
    where = f"ID register (0x{GLOBAL_ADDR['ID']:04X})"
    try:
        ident, resp = bus.read(GLOBAL_ADDR["ID"])
    except MbaError as exc:           # no answer, or not the bus's
        raise MbaError(f"no MBA coprocessor answers (expected 0x{COPRO_ID:08X} in its "
                       f"{where}): {exc}") from None
    if resp or ident != COPRO_ID:
        raise MbaError(f"no MBA coprocessor: its {where} reads 0x{ident:08X}"
                       f"{_resp_text(resp)}, expected 0x{COPRO_ID:08X}")
    config, resp = bus.read(GLOBAL_ADDR["CONFIG"])
    # CONFIG: DECODERS [7:0], WINDOW_BITS [15:8] (regmap.GLOBAL_REGISTERS)
    window_bits = WINDOW_BYTES.bit_length() - 1
    want = len(shapes) | window_bits << 8
    if resp or config != want:
        raise MbaError(f"the coprocessor's CONFIG (0x{GLOBAL_ADDR['CONFIG']:04X}) reads "
                       f"{config & 0xFF} decoders in {config >> 8 & 0xFF}-bit windows"
                       f"{_resp_text(resp)}, expected {len(shapes)} in {window_bits}-bit "
                       "windows (one per module of the agent)")
    try:
        return Coprocessor(bus, shapes)
    except BusError as exc:           # an answer, but not a decoder's
        raise MbaError(f"the coprocessor's decoders do not answer: {exc}") from None


def _resp_text(resp):
    return "" if resp == 0 else f" with response {resp} (not OKAY)"


@dataclass
class Decision:
    """The agent's answer to one sensation.

    Attributes
    ----------
    y : float
        The wheel command in [-1, 1] (0 while the backward model steers).
    steps : dict
        Module name -> :class:`~firmware.template.ModuleStep` of every template
        that ran.
    """

    y: float
    steps: dict


class Agent:
    """The modular behavioural agent: templates built from declarations.

    Parameters
    ----------
    buses
        The decoders (module docstring).
    config : AgentConfig, optional
        Default: the built-in defaults.
    modules : Declaration or sequence of Primitive / Composition, optional
        The agent: a declaration (:mod:`firmware.declaration`; default the paper's,
        Fig. 1) or Python declarations of its modules (then it is not recorded in
        checkpoints, and its root is the last module no composition uses).
    bases : sequence of int, optional
        With a single bus: the window of each module's decoder.
    """

    def __init__(self, buses, config=None, modules=None, *, bases=None):
        self.config = config if config is not None else AgentConfig()
        if modules is None:
            modules = paper_declaration()
        self.declaration = modules if isinstance(modules, Declaration) else None
        self.declarations = tuple(modules.modules if self.declaration else modules)
        self.by_name = check_declarations(self.declarations)
        self.module_configs = self.config.module_configs(self.declarations)
        drivers = self._drivers(buses, bases)
        self.templates = {}
        for k, (d, mc, drv) in enumerate(zip(self.declarations, self.module_configs, drivers)):
            try:
                drv.configure(mc.arm, ranges=mc.ranges)
            except MbaError as exc:
                raise MbaError(f"{self.config.source}: [modules.{d.name}]: {exc}") from None
            drv.clear()
            rng = np.random.default_rng([self.config.seed, k])
            cls = CompositionTemplate if d.is_composition else PrimitiveTemplate
            self.templates[d.name] = cls(d, mc, drv, rng, self.config.senses)
        self._parent = {c: d.name for d in self.declarations for c in d.children}
        #: The module that drives the wheel when the whole agent runs.
        self.root = self.declaration.root if self.declaration else self.default_root()
        self.steps = 0
        self.paused = False

    def shapes(self):
        return [mc.shape for mc in self.module_configs]

    def _drivers(self, buses, bases):
        decls, mcs = self.declarations, self.module_configs
        n = len(decls)
        if isinstance(buses, Coprocessor):
            drivers = buses.drivers
            if len(drivers) != n:
                raise MbaError(f"the coprocessor has {len(drivers)} decoders; this agent needs {n}")
            for d, mc, drv in zip(decls, mcs, drivers):
                if drv.params != mc.shape:
                    raise MbaError(f"module {d.name}: the coprocessor's decoder has shape "
                                   f"{drv.params.to_dict()}, the configuration asks for "
                                   f"{mc.shape.to_dict()}")
            return drivers
        if isinstance(buses, dict):
            missing = [d.name for d in decls if d.name not in buses]
            if missing:
                raise MbaError(f"no bus for module(s) {', '.join(missing)}")
            buses = [buses[d.name] for d in decls]
        elif isinstance(buses, (list, tuple)):
            if len(buses) != n:
                raise MbaError(f"{len(buses)} buses for {n} modules; one per module, in "
                               f"the order {', '.join(d.name for d in decls)}")
        else:
            if bases is None:
                bases = [k * WINDOW_BYTES for k in range(n)]
            if len(bases) != n:
                raise MbaError(f"{len(bases)} decoder bases for {n} modules")
            return [ArmDecoderDriver(buses, mc.shape, base=b) for mc, b in zip(mcs, bases)]
        return [ArmDecoderDriver(bus, mc.shape) for bus, mc in zip(buses, mcs)]

    # ------------------------------------------------------------------ running
    def begin_episode(self):
        """A new run: every template's traces cleared (weights and tables kept)."""
        for t in self.templates.values():
            t.reset_trial()
        self.paused = False

    def subtree(self, name):
        """``name`` and every module below it."""
        out = [name]
        for c in self.by_name[name].children:
            out.extend(self.subtree(c))
        return out

    def default_root(self):
        """The module no composition uses (the last such one declared)."""
        roots = [d.name for d in self.declarations if d.name not in self._parent]
        return roots[-1]

    def step(self, s, *, root=None, learn=True, explore=True):
        """One control step: sensation in, wheel command out.

        Parameters
        ----------
        s : Sensation
        root : str, optional
            The module that drives the wheel (default :attr:`root`), e.g.
            ``"goal_seeking"`` to run goal seeking alone.
        learn : bool
            Update the critics and actors.
        explore : bool
            Exploration noise (off: only the tie-breaking noise).

        Returns
        -------
        Decision
        """
        root = root or self.root
        if root not in self.by_name:
            raise MbaError(f"unknown root module {root!r}; modules: {', '.join(self.by_name)}")
        self.steps += 1
        steps = {}
        if s.restart:
            self.begin_episode()
        if s.reversing:
            # the backward model moved the car: nothing to learn from this transition
            if not self.paused:
                self.begin_episode()
            if s.learning_paused:
                self.paused = True
                return Decision(0.0, steps)
            self.paused = False
            for t in self.templates.values():
                t.reset_trial()
        elif s.learning_paused:
            # the bump step: learn what led here, then the backward model takes over
            penalty = self.config.senses.bump_penalty
            reward = -penalty if penalty else None
            for t in self.templates.values():
                if t.in_trial:
                    steps[t.name] = t.step(s, learn=learn, explore=explore, act=False,
                                           reward=reward)
            self.begin_episode()
            self.paused = True
            return Decision(0.0, steps)
        ran = set()
        y = self._run(root, s, 1.0, steps, ran, learn, explore)
        for name, t in self.templates.items():
            if name not in ran and t.in_trial:
                t.reset_trial()
        return Decision(max(-1.0, min(1.0, y)), steps)

    def _run(self, name, s, weight, steps, ran, learn, explore):
        t = self.templates[name]
        ms = t.step(s, learn=learn, explore=explore, weight=weight)
        steps[name] = ms
        ran.add(name)
        if not t.decl.is_composition:
            return ms.y
        out = 0.0
        for child, w in zip(t.decl.children, t.mix(ms.y)):
            if w > 0.0:
                out += w * self._run(child, s, weight * w, steps, ran, learn, explore)
        ms.out = out
        return out

    def end_episode(self, s=None, *, learn=True):
        """The run is over: learn the last transition (into ``s``) and clear the traces."""
        if s is not None and not s.reversing and not s.restart:
            for t in self.templates.values():
                if t.in_trial:
                    t.step(s, learn=learn, act=False)
        self.begin_episode()

    # ------------------------------------------------------------------ inspection
    def neurons_used(self):
        """Module name -> neurons in use in its decoder (after its last decode)."""
        return {name: t.used for name, t in self.templates.items()}

    def state(self):
        """Everything a checkpoint holds, per module (see :mod:`firmware.checkpoint`)."""
        return {name: t.state() for name, t in self.templates.items()}

    def apply_fixed_registers(self):
        """Write every decoder's T_MIN, PR_MIN, RATES and PRUNE_AT from the configuration
        (after a checkpoint from another configuration; T_INI and the LFSR keep their
        state)."""
        for t in self.templates.values():
            regs = t.config.arm.registers(t.config.shape)
            drv = t.driver
            drv.write("T_MIN", regs["T_MIN"])
            drv.write("PR_MIN", regs["PR_MIN"])
            drv.write("PRUNE_AT", regs["PRUNE_AT"])
            drv.write("RATES", drv.map["RATES"].pack(ALPHA_SHIFT=regs["ALPHA_SHIFT"],
                                                     GAMMA_SHIFT=regs["GAMMA_SHIFT"],
                                                     ETA_SHIFT=regs["ETA_SHIFT"]))

    def load_state(self, states):
        for name, t in self.templates.items():
            t.load_state(states[name])
        self.begin_episode()
