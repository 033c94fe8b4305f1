"""The two templates of Sec. III-D (Figs. 2 and 5) and the declarations that make modules.

A module is *declared*, never coded: a :class:`Primitive` names its input function S,
its decoder input ranges and its reward function; a :class:`Composition` adds its
children and a mixer. One class, :class:`PrimitiveTemplate` (ARM decoder + critic +
actor), runs every primitive; :class:`CompositionTemplate` is that template plus a
mixer and runs every composition. Adding a primitive or a composition is a new
declaration and nothing else::

    def lean_left(s, senses):                       # S: raw integer decoder inputs
        return (round(s.phi), round(s.readings[0]))

    def lean_left_reward(before, after, senses):    # r in [-1, 0]
        return 0.0 if after.sensation.phi < -20 else -1.0

    LEAN = Primitive("lean_left", lean_left, lean_left_reward,
                     ranges=((-40, 40), (0, 660)))

The agent (:mod:`firmware.agent`) assembles templates from a list of
declarations and runs them top-down from a root module.

Timing of one step t of a template (docs/firmware.md, learning pitfall 1): decode S_t into the
active set U_t (resetting the weights and traces of a created or pruned neuron);
p(t) = sum v U_t; if a previous step of the same trial exists, the reward of the
previous action y_{t-1} and r_hat = r + gamma_d p(t) - p(t-1) update v and w through
traces that still hold U_{t-1} and y_{t-1}; then y_t is chosen and added to the
traces.

When is the reward of y_{t-1} known? A declaration says, with ``judges``:

- ``"outcome"`` (the primitives, Sec. IV): from what the action did, comparing the
  sensation before it and after it: ``reward(Moment(S_{t-1}, y_{t-1}), Moment(S_t,
  None))``, evaluated at step t;
- ``"choice"`` (the compositions, eqs. 17-18 and 20): eps(t) = |E[Y] - y(t)| judges
  the choice y(t) itself against the choice before: ``reward(Moment(S_{t-2},
  y_{t-2}), Moment(S_{t-1}, y_{t-1}))``, evaluated as soon as y_{t-1} is chosen and
  credited at step t like an outcome reward.

``before`` is None on the first step of a trial.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from collections.abc import Callable

import numpy as np

from hdl.contract.errors import MbaError
from .actor import Actor, sign
from .critic import Critic

__all__ = ["Sensation", "Moment", "Primitive", "Composition", "ModuleStep",
           "PrimitiveTemplate", "CompositionTemplate", "mix_pair", "unit_step",
           "step_reward", "JUDGES", "sign"]

JUDGES = ("outcome", "choice")


@dataclass(frozen=True, slots=True)
class Sensation:
    """What the firmware sees at one control step (and what it is told).

    Attributes
    ----------
    readings : tuple of float
        The eight range finders A..H, cm (A leftmost, C ahead, E rightmost; F, G, H
        rear). 660 = no echo.
    alpha : float
        Goal angle in the vehicle frame, degrees, > 0 = goal on the left.
    goal_distance : float
        GD, cm.
    phi : float
        Front-wheel angle, degrees, > 0 = right.
    reversing : bool
        The motion into this sensation was not the agent's (the backward model
        reversed): the transition is not learned.
    learning_paused : bool
        The agent's next output will be ignored (the backward model takes over):
        the transition into this sensation is learned, then learning pauses.
    restart : bool
        A new trial begins here (the simulator's rewind): traces are cleared and the
        transition into this sensation is not learned.
    """

    readings: tuple
    alpha: float
    goal_distance: float
    phi: float
    reversing: bool = False
    learning_paused: bool = False
    restart: bool = False

    @property
    def front(self):
        """Readings A..E."""
        return self.readings[:5]


@dataclass(frozen=True, slots=True)
class Moment:
    """A template's view of one step: the sensation and the output it chose (or None)."""

    sensation: Sensation
    y: float | None


def mix_pair(y):
    """The mixer of eqs. (16) and (19), normalised (docs/paper.md R30).

    ``out = (y/2 + 0.5) * out_first + (0.5 - y/2) * out_second``: the weights of the
    two children for the composition's own output ``y``.
    """
    return (0.5 + 0.5 * y, 0.5 - 0.5 * y)


def unit_step(x, u_zero=1.0):
    """u(x): 0 below 0, 1 above, ``u_zero`` at 0 (docs/firmware.md, learning pitfall 5)."""
    return 1.0 if x > 0 else (0.0 if x < 0 else u_zero)


def step_reward(now, before, tolerance, u_zero=1.0):
    """The paper's reward rule on a non-negative error measure m (|theta| or eps).

    ``r = 0`` if ``m(t) < tolerance``, else ``r = -u(m(t) - m(t-1))``. With no
    ``before`` (first step of a trial) the change counts as 0.
    """
    if now < tolerance:
        return 0.0
    return -unit_step(0.0 if before is None else now - before, u_zero)


@dataclass(frozen=True)
class Primitive:
    """Declaration of a primitive module (an instance of the primitive template).

    Parameters
    ----------
    name : str
        Unique name; also the key of its ``[modules.NAME]`` configuration table.
    inputs : callable
        ``S(sensation, senses) -> sequence of numbers``: the decoder's raw inputs
        (rounded to integers; one per decoder dimension).
    reward : callable
        ``reward(before, after, senses) -> float`` in [-1, 0] (see ``judges``):
        ``before`` and ``after`` are :class:`Moment` or ``before`` None.
    ranges : tuple of (int, int)
        Default raw range of each input (the normaliser maps it onto the decoder's
        codes); ``[modules.NAME] ranges`` overrides it.
    judges : {"outcome", "choice"}
        When the reward of an action is known (module docstring).
    oracle : callable, optional
        ``oracle(sensation, senses) -> y`` the output the reward asks for, 0 for "no
        preference"; for metrics and tests only, never for learning.
    doc : str
    expected : callable, optional
        ``expected(sensation, senses)``: what the reward aims for (a primitive's
        expected steering angle, Table I; a composition's E[Y]); for the reference
        policy, metrics and tests.
    learning : tuple of (key, value)
        The module's own defaults of configuration keys (``[modules.NAME]`` keys:
        decoder shape, constants); a configuration's ``[modules.NAME]`` overrides them.
    """

    name: str
    inputs: Callable
    reward: Callable
    ranges: tuple
    judges: str = "outcome"
    oracle: Callable | None = None
    doc: str = ""
    expected: Callable | None = None
    learning: tuple = ()

    @property
    def dims(self):
        return len(self.ranges)

    children = ()
    is_composition = False

    def check(self):
        if not isinstance(self.name, str) or not self.name.isidentifier():
            raise MbaError(f"module name {self.name!r} is not allowed; allowed: an identifier")
        if self.judges not in JUDGES:
            raise MbaError(f"module {self.name}: judges = {self.judges!r} is not allowed; "
                           f"allowed: {', '.join(JUDGES)}")
        if not 1 <= self.dims <= 8:
            raise MbaError(f"module {self.name}: {self.dims} inputs; allowed: 1 to 8")
        if not callable(self.inputs) or not callable(self.reward):
            raise MbaError(f"module {self.name}: inputs and reward must be callables")


@dataclass(frozen=True)
class Composition(Primitive):
    """Declaration of a composition: a primitive template plus a mixer over children.

    Parameters (beyond :class:`Primitive`)
    ----------
    children : tuple of str
        The modules it mixes, in the mixer's order.
    mixer : callable
        ``mixer(y) -> weights``, one weight >= 0 per child; the composition's output
        is ``sum(weight_k * out_k)``. Default: :func:`mix_pair` (eqs. 16, 19).
    """

    judges: str = "choice"
    children: tuple = ()
    mixer: Callable = mix_pair
    is_composition = True

    def check(self):
        super().check()
        if not self.children:
            raise MbaError(f"composition {self.name}: no children")


@dataclass(slots=True)
class ModuleStep:
    """What one template did in one step (for traces and metrics).

    ``y`` is the module's own output (the actor's sign); ``out`` what it passed up
    (a composition's mixed command); ``weight`` the share of the wheel command it
    had (product of the mixer weights above it); ``reward`` and ``r_hat`` are those
    of the transition learned at this step (None if none).
    """

    name: str
    y: float
    out: float
    weight: float
    active: tuple
    created: int | None
    pruned: int | None
    full: bool
    used: int
    p: float
    reward: float | None
    r_hat: float | None


class PrimitiveTemplate:
    """ARM decoder + critic + actor: the one implementation of every primitive.

    Parameters
    ----------
    decl : Primitive
    config : ModuleConfig
    driver : ArmDecoderDriver
        The module's decoder; configured here.
    rng : numpy.random.Generator
        Source of the exploration noise.
    senses : Senses
    """

    def __init__(self, decl, config, driver, rng, senses):
        self.decl = decl
        self.name = decl.name
        self.config = config
        self.driver = driver
        self.rng = rng
        self.senses = senses
        n = config.shape.neurons
        lc = config.learner
        self.critic = Critic(n, lc.beta, lc.lam, lc.discount)
        self.actor = Actor(n, lc.actor_rate, lc.delta, lc.actor_limit)
        self.noise = lc.noise
        self.tie_noise = lc.tie_noise
        self.used = 0
        self._raw_lim = (-32768, 32767)
        self.reset_trial()

    # --------------------------------------------------------------------- state
    def reset_trial(self):
        """Forget the last step: clear both traces; the next step learns nothing."""
        self.critic.clear_trace()
        self.actor.clear_trace()
        self._last = None
        self._p_last = 0.0
        self._pending = None

    @property
    def in_trial(self):
        return self._last is not None

    def reset_neuron(self, j):
        self.critic.reset_neuron(j)
        self.actor.reset_neuron(j)

    def raw_inputs(self, s):
        """S of the declaration, as the decoder's 16-bit signed raw inputs."""
        lo, hi = self._raw_lim
        out = []
        for k, x in enumerate(self.decl.inputs(s, self.senses)):
            try:
                finite = math.isfinite(x)
            except OverflowError:               # an integer beyond float (Python inputs)
                finite = False
            if not finite:
                raise MbaError(f"module {self.name}: input {k} is {x}, not a finite number; "
                               "allowed: inputs that stay finite (see its declaration)")
            x = int(round(x))
            out.append(lo if x < lo else hi if x > hi else x)
        return out

    # --------------------------------------------------------------------- one step
    def step(self, s, *, learn=True, explore=True, act=True, weight=1.0, reward=None):
        """One control step of this template on sensation ``s``.

        Parameters
        ----------
        learn : bool
            Update v and w (the decoder adapts in any case: it is the hardware's).
        explore : bool
            Exploration noise of standard deviation ``noise``; else ``tie_noise``.
        act : bool
            Choose an action. False: learn the transition into ``s`` and end the
            trial (the backward model takes over).
        weight : float
            Share of the wheel command (recorded only).
        reward : float, optional
            The reward of the transition into ``s``, in place of the declaration's
            rule (the bump penalty, :attr:`~firmware.config.Senses.bump_penalty`).

        Returns
        -------
        ModuleStep
        """
        res = self.driver.decode(self.raw_inputs(s))
        if res.created is not None:
            self.reset_neuron(res.created)
        if res.pruned is not None:
            self.reset_neuron(res.pruned)
        self.used = res.used + (res.created is not None) - (res.pruned is not None)
        active = res.active
        critic, actor = self.critic, self.actor
        p = critic.value(active)
        r = r_hat = None
        if self._last is not None:
            if reward is not None:
                r = float(reward)
            elif self.decl.judges == "outcome":
                r = float(self.decl.reward(self._last, Moment(s, None), self.senses))
            else:
                r = self._pending
            r_hat = critic.td_error(r, p, self._p_last)
            if not math.isfinite(r_hat):
                raise MbaError(f"module {self.name}: the critic diverged (r_hat = {r_hat}); "
                               "allowed: a smaller beta or discount, and pruning on "
                               "(pr_min < 1)")
            if learn:
                critic.learn(r_hat)
                actor.learn(r_hat)
        if not act:
            self.reset_trial()
            return ModuleStep(self.name, 0.0, 0.0, 0.0, active, res.created, res.pruned,
                              res.full, self.used, p, r, r_hat)
        sigma = self.noise if explore else self.tie_noise
        y = actor.act(active, self.rng.normal(0.0, sigma) if sigma > 0 else 0.0)
        moment = Moment(s, y)
        if self.decl.judges == "choice":
            self._pending = float(self.decl.reward(self._last, moment, self.senses))
        critic.update_trace(active)
        actor.update_trace(active, y)
        self._last = moment
        self._p_last = p
        return ModuleStep(self.name, y, y, weight, active, res.created, res.pruned, res.full,
                          self.used, p, r, r_hat)

    # --------------------------------------------------------------------- checkpoint
    def state(self):
        """Decoder table and registers, critic and actor weights, noise generator."""
        table = self.driver.read_table()
        n = self.config.shape.dims
        arr = np.zeros((len(table), 3 + n), dtype=np.int64)
        for j, (valid, t, pr, c) in enumerate(table):
            arr[j, 0], arr[j, 1], arr[j, 2] = int(valid), t, pr
            arr[j, 3:] = c
        return {"table": arr, "registers": self.driver.registers(),
                "v": self.critic.v.copy(), "w": self.actor.w.copy(),
                "rng": self.rng.bit_generator.state}

    def load_state(self, state):
        from .driver import Neuron

        arr = state["table"]
        self.driver.write_table([Neuron(row[0], row[1], row[2], row[3:]) for row in arr.tolist()])
        self.driver.load_registers(state["registers"])
        self.critic.v[:] = state["v"]
        self.actor.w[:] = state["w"]
        self.rng.bit_generator.state = state["rng"]
        self.used = int(arr[:, 0].sum())
        self.reset_trial()


class CompositionTemplate(PrimitiveTemplate):
    """The composition template: the primitive template plus a mixer (Fig. 5)."""

    def mix(self, y):
        """Weights of the children for output ``y`` (eqs. 16, 19)."""
        w = tuple(float(x) for x in self.decl.mixer(y))
        if len(w) != len(self.decl.children):
            raise MbaError(f"composition {self.name}: its mixer gave {len(w)} weights for "
                           f"{len(self.decl.children)} children")
        return w
