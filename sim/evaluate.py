"""The evaluation protocol: how every figure of ``docs/results.md`` is measured.

One protocol for the paper's experiments, the baselines, the generalisation maps and
the sweeps (:class:`Protocol`):

- ``seeds`` training seeds (10): for each, a fresh agent trained on the scenario (or a
  mix of maps) with that seed (:func:`sim.train.train`: start jitter, the protocol's
  sensor noise, exploration on);
- ``starts`` evaluation starts per trained agent (10): the scenario's start jittered
  by up to 15 cm in x and y and 8 degrees, the eight URFs with Gaussian noise of 2 cm
  and 2% dropout (a scenario with its own ``[sensors]`` table keeps it), drawn from
  ``default_rng([EVAL_STREAM, seed, start])``, never a training world's stream;
- exploration **off** (only the tie-breaking noise), and each start run twice from the
  same trained state: learning on (the paper's robot kept learning) and learning off
  (the frozen policy). Every start begins from the trained state, so the 10 starts of
  a seed are independent;
- the evaluation on the golden model, or on the coprocessor's RTL under Icarus or
  Verilator (:func:`evaluate_starts`), where every episode's decoder trace digest must
  equal the model's.

Policies (:data:`POLICIES`): ``arm`` (the agent, trained), ``untrained`` (the same
agent before any training), ``grid:G`` (the same critic-actor with the fixed-grid
decoder of :mod:`hdl.contract.grid`, trained the same way; model backend) and
``reference`` (the hand-written oracle of :mod:`sim.reference`, the ceiling; it has no
training and no learning, its runs are listed under learning on and off alike).

A run's record (:func:`run_record`) holds its reach, steps, bumps, path length,
clearance and bump loops (:func:`sim.world.metrics.bump_loops`); :func:`aggregate`
turns records into the table's row: success with its 95% Wilson interval, means, and
the runs without a bump loop.
"""

from __future__ import annotations

import csv
import io
import math
import statistics
import time
from dataclasses import dataclass

import numpy as np

from firmware.checkpoint import checkpoint_of, restore
from hdl.contract.errors import MbaError
from .cosim.backends import make_agent, parse_decoder
from .loop import DecoderDigest, run_episode, task_root
from .reference import drive
from .train import DEFAULT_JITTER, train
from .world.metrics import RunMetrics
from .world.scenario import load_scenario
from .world.sensors import SensorParams
from .world.world import World

__all__ = ["Protocol", "POLICIES", "EVAL_STREAM", "policy_decoder", "train_policy",
           "train_agent", "evaluate_agent", "evaluate_starts", "neurons_by_module",
           "evaluate_reference", "evaluate_cell",
           "run_record", "records_csv", "aggregate", "wilson_interval", "RECORD_FIELDS"]

#: First word of every evaluation world's seed sequence ("EVAL"): no training world
#: (seeded ``[seed, episode]``) draws the same numbers.
EVAL_STREAM = 0x4556414C
#: The policy names a protocol run accepts (``grid:G`` for any G >= 1).
POLICIES = ("arm", "untrained", "grid:G", "reference")
#: The columns of a run record, in table order.
RECORD_FIELDS = ("policy", "scenario", "seed", "start", "learning", "reached", "steps",
                 "bumps", "bump_loops", "path_length_cm", "min_clearance_cm",
                 "final_goal_distance_cm", "neurons")


@dataclass(frozen=True)
class Protocol:
    """The evaluation protocol's constants (module docstring).

    Attributes
    ----------
    seeds : int
        Training seeds 0 .. seeds-1.
    starts : int
        Evaluation starts per trained agent.
    start_jitter : (float, float)
        Start perturbation: up to this many cm in x and y, and degrees of heading.
    noise_sigma : float
        Range-finder noise (cm) unless the scenario has a ``[sensors]`` table.
    dropout : float
        Probability that a reading is lost, likewise.
    """

    seeds: int = 10
    starts: int = 10
    start_jitter: tuple = DEFAULT_JITTER
    noise_sigma: float = 2.0
    dropout: float = 0.02

    def __post_init__(self):
        for name in ("seeds", "starts"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise MbaError(f"protocol {name} = {v!r} is not allowed; allowed: an integer >= 1")
        if not (self.noise_sigma >= 0 and 0 <= self.dropout < 1):
            raise MbaError(f"protocol noise_sigma = {self.noise_sigma!r}, dropout = "
                           f"{self.dropout!r}: allowed noise_sigma >= 0, 0 <= dropout < 1")

    def sensors(self, scenario):
        """The range finders of a run in ``scenario``: its own ``[sensors]``, else ours."""
        sc = load_scenario(scenario)
        if sc.sensors_given:
            return SensorParams(noise_sigma=sc.noise_sigma, dropout=sc.dropout)
        return SensorParams(noise_sigma=self.noise_sigma, dropout=self.dropout)

    def world(self, scenario, **options):
        """A world of ``scenario`` under the protocol (jitter, sensors); ``options``:
        any other :class:`~sim.world.world.World` option (the backward model's, say)."""
        sc = load_scenario(scenario)
        return World(sc, sensors=self.sensors(sc), start_jitter=self.start_jitter, **options)

    @staticmethod
    def start_seed(seed, start):
        """The seed sequence of evaluation start ``start`` of training seed ``seed``."""
        return [EVAL_STREAM, int(seed), int(start)]

    @classmethod
    def start_rng(cls, seed, start):
        """The generator of evaluation start ``start`` of training seed ``seed``."""
        return np.random.default_rng(cls.start_seed(seed, start))


def policy_decoder(policy):
    """The decoder a policy runs on (``None`` = ARM), checking the name."""
    if policy in ("arm", "untrained", "reference"):
        return None
    if str(policy).startswith("grid:"):
        parse_decoder(policy)
        return policy
    raise MbaError(f"policy {policy!r} is not allowed; allowed: arm, untrained, grid:G, "
                   "reference")


def train_agent(scenario, episodes, seed, decoder=None, protocol=Protocol(), config=None,
                checkpoint=None, agent=None):
    """:func:`sim.train.train` under the protocol's jitter and (the first map's)
    sensors; returns ``(TrainResult, checkpoint of the agent)``. The checkpoint's
    info records the decoder (``train`` does). From a ``checkpoint`` it goes on
    counting episodes: the agent is the one a single longer training gives.
    ``agent``: the declaration (default the checkpoint's, else the paper's)."""
    first = scenario[0] if isinstance(scenario, (list, tuple)) else scenario
    sens = protocol.sensors(first)
    res = train(scenario, episodes, seed=seed, config=config, checkpoint=checkpoint,
                modules=agent, decoder=decoder, start_jitter=protocol.start_jitter,
                noise_sigma=sens.noise_sigma, dropout=sens.dropout)
    return res, checkpoint_of(res.agent, res.info)


def train_policy(policy, scenario, seed, episodes, protocol=Protocol(), config=None,
                 agent=None):
    """Train ``policy``'s agent with ``seed``; returns ``(checkpoint, seconds)``.

    ``untrained`` gets a fresh agent (0 episodes); ``scenario`` may be a list (a mix)."""
    decoder = policy_decoder(policy)
    if policy == "reference":
        raise MbaError("the reference policy is not trained")
    t0 = time.perf_counter()
    _, ck = train_agent(scenario, 0 if policy == "untrained" else episodes, seed, decoder,
                        protocol, config, agent=agent)
    return ck, time.perf_counter() - t0


def run_record(policy, scenario, seed, start, learning, metrics, neurons=0):
    """One run's row (:data:`RECORD_FIELDS`)."""
    m = metrics
    return {"policy": policy, "scenario": scenario, "seed": int(seed), "start": int(start),
            "learning": bool(learning), "reached": bool(m.reached_goal), "steps": int(m.steps),
            "bumps": int(m.bumps), "bump_loops": int(m.bump_loops),
            "path_length_cm": round(float(m.path_length), 1),
            "min_clearance_cm": round(float(m.min_clearance), 1),
            "final_goal_distance_cm": round(float(m.final_goal_distance), 1),
            "neurons": int(neurons)}


def evaluate_agent(checkpoint, scenario, seed, protocol=Protocol(), *, learn=True,
                   policy="arm", starts=None, backend="model", build_root=None):
    """The protocol's starts of one trained agent; returns their records.

    Each start restores ``checkpoint`` into a fresh agent (on the decoder the
    checkpoint's info names), then runs one episode with exploration off."""
    n = protocol.starts if starts is None else starts
    return evaluate_starts(checkpoint, [(scenario, seed, j, learn) for j in range(n)],
                           protocol, policy=policy, backend=backend, build_root=build_root)


def evaluate_starts(checkpoint, cases, protocol=Protocol(), *, policy="arm", backend="model",
                    build_root=None):
    """Evaluation episodes of one trained agent: ``cases`` is a list of
    ``(scenario, seed, start, learn)``; returns one record each, in order.

    ``backend="model"`` runs them here; ``icarus`` or ``verilator`` in one cocotb
    simulation of the coprocessor (:func:`sim.cosim.episodes_job.run_episodes`,
    built under ``build_root``), each episode from the restored checkpoint, and in
    lockstep with the model: the decoder trace digest of every episode must equal the
    model's, else :class:`MbaError`."""
    cases = [(load_scenario(sc), seed, j, learn) for sc, seed, j, learn in cases]
    decoder = checkpoint.info.get("decoder")
    if backend not in ("model", "icarus", "verilator"):
        raise MbaError(f"evaluation backend {backend!r} is not allowed; allowed: model, "
                       "icarus, verilator")
    if backend != "model" and decoder is not None:
        raise MbaError(f"decoder {decoder!r} exists on the model backend only, not on "
                       f"{backend!r}")
    worlds = {}                     # one world per scenario object (two maps may share a name)
    out, digests, roots = [], [], []
    lockstep = backend != "model"   # the digests are only for the RTL's comparison
    for sc, seed, j, learn in cases:
        if id(sc) not in worlds:
            worlds[id(sc)] = protocol.world(sc)
        agent = make_agent("model", checkpoint.config, checkpoint.declaration, decoder=decoder)
        restore(agent, checkpoint)
        digest = DecoderDigest()
        root = task_root(agent, sc.task)
        res = run_episode(agent, worlds[id(sc)], root=root, learn=learn,
                          explore=False, rng=protocol.start_rng(seed, j),
                          on_step=digest.add_step if lockstep
                          else None)
        digests.append(digest.hexdigest())
        roots.append(root)
        out.append(run_record(policy, sc.name, seed, j, learn, res.metrics,
                              sum(res.neurons.values())))
    if backend == "model":
        return out
    from .cosim.episodes_job import run_episodes
    episodes = []
    for (sc, seed, j, learn), root in zip(cases, roots):
        sens = protocol.sensors(sc)
        episodes.append({"scenario": sc.to_dict(), "noise_sigma": sens.noise_sigma,
                         "dropout": sens.dropout, "start_jitter": list(protocol.start_jitter),
                         "rng": protocol.start_seed(seed, j), "learn": bool(learn),
                         "root": root})
    rtl = run_episodes(backend, checkpoint, episodes, build_root=build_root)
    recs = []
    for k, ((sc, seed, j, learn), got) in enumerate(zip(cases, rtl)):
        if got["decoder_trace_sha256"] != digests[k]:
            raise MbaError(f"{backend} and the model differ: {sc.name}, seed {seed}, start "
                           f"{j}, learning {'on' if learn else 'off'}: decoder trace "
                           f"{got['decoder_trace_sha256'][:16]} on the RTL, "
                           f"{digests[k][:16]} on the model")
        recs.append(run_record(policy, sc.name, seed, j, learn, RunMetrics(**got["metrics"]),
                               got["neurons"]))
    return recs


def neurons_by_module(checkpoint):
    """Neurons in use in each module's decoder table of a checkpoint."""
    return {m["name"]: int(checkpoint.states[m["name"]]["table"][:, 0].sum())
            for m in checkpoint.modules}


def evaluate_reference(scenario, seed, protocol=Protocol(), starts=None):
    """The reference policy from the starts of training seed ``seed`` (the same worlds
    as the agents'); one record per start for learning on and one for off."""
    sc = load_scenario(scenario)
    world = protocol.world(sc)
    out = []
    for j in range(protocol.starts if starts is None else starts):
        m = drive(world, rng=protocol.start_rng(seed, j))
        for learn in (True, False):
            out.append(run_record("reference", sc.name, seed, j, learn, m))
    return out


def evaluate_cell(policy, scenario, seed, episodes, protocol=Protocol(), *, train_on=None,
                  config=None, agent=None):
    """Everything the protocol does for one (policy, scenario, seed): train (on
    ``train_on``, default the scenario itself) the ``agent`` declaration (default the
    paper's), then every start with learning on and off. Returns ``(records,
    train_seconds)``."""
    if policy == "reference":
        return evaluate_reference(scenario, seed, protocol), 0.0
    ck, secs = train_policy(policy, train_on if train_on is not None else scenario, seed,
                            episodes, protocol, config, agent)
    recs = []
    for learn in (True, False):
        recs += evaluate_agent(ck, scenario, seed, protocol, learn=learn, policy=policy)
    return recs, secs


def records_csv(records):
    """Run records as CSV text, one row each, the columns of :data:`RECORD_FIELDS`."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=RECORD_FIELDS, lineterminator="\n")
    w.writeheader()
    w.writerows({k: r[k] for k in RECORD_FIELDS} for r in records)
    return buf.getvalue()


def wilson_interval(successes, n, z=1.959964):
    """The 95% Wilson score interval of a success rate, ``(low, high)``."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    lo = 0.0 if successes == 0 else max(0.0, c - h)
    hi = 1.0 if successes == n else min(1.0, c + h)
    return (lo, hi)


def aggregate(records):
    """One table row of a list of run records.

    Returns
    -------
    dict
        ``runs``, ``reached``, ``success``, ``ci95`` (Wilson), means of ``bumps``,
        ``steps``, ``path_length_cm``, ``min_clearance_cm`` over all runs,
        ``steps_reached`` (mean steps of the runs that reached), ``bump_loops``
        (total), ``loop_free`` (share of runs without a bump loop), ``neurons``.
    """
    n = len(records)
    if n == 0:
        raise MbaError("aggregate: no runs")
    k = sum(r["reached"] for r in records)
    ok = [r["steps"] for r in records if r["reached"]]

    def mean(key):
        return statistics.mean(r[key] for r in records)

    lo, hi = wilson_interval(k, n)
    return {"runs": n, "reached": k, "success": k / n, "ci95": (lo, hi),
            "bumps": mean("bumps"), "steps": mean("steps"),
            "steps_reached": statistics.mean(ok) if ok else None,
            "path_length_cm": mean("path_length_cm"),
            "min_clearance_cm": mean("min_clearance_cm"),
            "bump_loops": sum(r["bump_loops"] for r in records),
            "loop_free": sum(r["bump_loops"] == 0 for r in records) / n,
            "neurons": mean("neurons")}
