"""Closed-loop soak of the whole agent (not in CI): long runs, learning on, on the
golden model and on Verilator in lockstep with it.

    python bench/soak/closed_loop.py [--model-steps 1000000] [--verilator-steps 100000]
                                     [--seed 0] [--json OUT] [--build-dir DIR]

Episode k of a soak runs scenario ``SCENARIOS[k % 4]`` (the four built-in scenarios in
turn: open place, corridor, simple workspace, two rooms) with one agent whose
decoders, critics and actors persist from episode to episode, as in training:
learning and exploration on, each scenario's task module driving, the world
generator ``numpy.random.default_rng([seed, k])`` (start jitter of
``sim.train.DEFAULT_JITTER``, sensor noise). One world per scenario, reused.

Three parts, in this order:

1. **lockstep reference** (model, this process): a fresh agent runs episodes 0..E-1,
   E the first count whose steps reach ``--verilator-steps``; each episode's decoder
   digest (:class:`sim.loop.DecoderDigest` over every decode of the episode, the
   end-of-episode learning decodes included) and a digest of every critic and actor
   weight and trace at its end are kept.
2. **verilator**: the same E episodes in ONE cocotb simulation of the coprocessor's
   Verilog (five ARM decoders; built once, ``bench/soak/tb_closed_loop.py``), the
   world and the firmware inside the simulator's process as in ``mba run --backend
   verilator``; after each episode its digests are compared with part 1's, and the
   first mismatch is reported with its episode and stops the part. At the end the
   whole agent state (decoder tables and registers read over the bus, weights,
   noise generators) is compared.
3. **model soak** (this process): a fresh agent runs episodes until ``--model-steps``;
   its first E episodes must repeat part 1's digests exactly (determinism).

Every part checks: every value finite (each step: the wheel command and every
module's y, out, p, reward and r_hat; each episode's end: the rewards, every critic
and actor weight and trace); the decoder outputs in range (active indices and neuron
counts within N); the weights bounded (``--v-bound`` for the critics' |v|,
``--w-bound`` for the actors' |w|; ``--w-bound inf`` only reports the actors' drift,
docs/soak.md); and samples the resident
memory (VmRSS of the process running the loop: the simulator's for part 2, from
inside the cocotb test) every ``--rss-every`` episodes. A summary table is printed
and, with ``--json OUT``, written as JSON. The exit status is 0 only if every part
ran its steps with no mismatch, no non-finite value and no bound exceeded.

The first Verilator build of a ``--build-dir`` takes about a minute; later runs reuse
it (a few seconds, unless the generated Verilog changed), so a smoke
(``--model-steps 2000 --verilator-steps 500``) takes a few seconds.
"""

from __future__ import annotations

import argparse
import datetime
import hashlib
import json
import math
import os
import platform
import resource
import shlex
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from sim.loop import DecoderDigest, run_episode, task_root
from sim.train import DEFAULT_JITTER
from sim.world import BUILTIN_SCENARIOS, World, load_scenario

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
#: The scenarios of the soak, in episode order (episode k runs SCENARIOS[k % 4]).
SCENARIOS = tuple(BUILTIN_SCENARIOS)
#: Environment variable naming the Verilator part's job file (tb_closed_loop).
JOB_ENV = "MBA_SOAK_CL_JOB"
DEFAULT_BUILD_DIR = "/tmp/mba-soak-closed-loop-build"


# ---------------------------------------------------------------------- memory
def _status_kb(key):
    """A ``kB`` field of /proc/self/status (VmRSS, VmHWM), or None."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith(key + ":"):
                    return int(line.split()[1])
    except OSError:
        pass
    return None


def rss_kb():
    """Resident set size of this process now, kB (resource's peak if no /proc)."""
    v = _status_kb("VmRSS")
    return v if v is not None else resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


def peak_rss_kb():
    """Peak resident set size of this process over its life, kB."""
    v = _status_kb("VmHWM")
    return v if v is not None else resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


# ---------------------------------------------------------------------- digests
def weights_digest(agent):
    """SHA-256 of every critic and actor weight and trace (bit patterns), in module order."""
    h = hashlib.sha256()
    for name, t in agent.templates.items():
        h.update(name.encode())
        for a in (t.critic.v, t.critic.trace, t.actor.w, t.actor.trace):
            h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    return h.hexdigest()


def state_digest(agent):
    """SHA-256 of :meth:`Agent.state`: decoder tables and registers (read over the bus),
    weights, noise generators."""
    h = hashlib.sha256()
    for name, st in agent.state().items():
        h.update(name.encode())
        h.update(np.ascontiguousarray(st["table"], dtype=np.int64).tobytes())
        h.update(json.dumps(st["registers"], sort_keys=True).encode())
        h.update(np.ascontiguousarray(st["v"], dtype=np.float64).tobytes())
        h.update(np.ascontiguousarray(st["w"], dtype=np.float64).tobytes())
        h.update(json.dumps(st["rng"], sort_keys=True, default=str).encode())
    return h.hexdigest()


# ---------------------------------------------------------------------- the soak
def make_worlds(seed, scenarios=SCENARIOS):
    """One world per scenario, as ``sim.train.train`` builds them (scenario's sensors,
    bump mode and step limit, start jitter :data:`~sim.train.DEFAULT_JITTER`)."""
    return {name: World(load_scenario(name), seed=seed, start_jitter=DEFAULT_JITTER)
            for name in scenarios}


class Soak:
    """Runs the soak's episodes with ``agent`` and checks every episode.

    Parameters
    ----------
    agent : firmware.agent.Agent
        A fresh agent (its decoders on any backend); it keeps learning across episodes.
    seed : int
        Seeds the worlds: episode k's generator is ``default_rng([seed, k])``.
    label : str
        The part's name, for the progress lines.
    v_bound, w_bound : float
        A critic weight |v| or an actor weight |w| above these at an episode's end
        counts as divergence (the episode is counted in :attr:`bound_exceeded`).
    rss_every : int
        Sample the resident memory every this many episodes (and at the start and end).
    progress_every : int
        Print a progress line every this many steps.
    keep_records : bool
        Keep each episode's record (its digests) in :attr:`records`.
    cycle_counter, bus_counter : callable, optional
        Simulated clock cycles and bus accesses so far (the Verilator part).
    """

    def __init__(self, agent, seed, *, label, scenarios=SCENARIOS, v_bound=10.0, w_bound=1e3,
                 rss_every=20, progress_every=50_000, keep_records=False,
                 cycle_counter=None, bus_counter=None, log=None):
        self.agent = agent
        self.seed = int(seed)
        self.label = label
        self.scenarios = tuple(scenarios)
        self.worlds = make_worlds(self.seed, self.scenarios)
        self.v_bound, self.w_bound = float(v_bound), float(w_bound)
        self.rss_every = max(1, int(rss_every))
        self.progress_every = max(1, int(progress_every))
        self.keep_records = keep_records
        self.cycle_counter, self.bus_counter = cycle_counter, bus_counter
        self.log = log or (lambda msg: print(msg, flush=True))
        self.records = []
        self.steps = 0
        self.episodes = 0
        self.decodes = 0
        self.mismatches = 0
        self.first_mismatch = None
        self.nonfinite = 0
        self.first_nonfinite = None
        self.out_of_range = 0          # decoder outputs or neuron counts outside N
        self.first_out_of_range = None
        self.bound_exceeded = 0        # episodes ending with |v| or |w| above its bound
        self.first_bound_exceeded = None
        self.per_scenario = {n: {"episodes": 0, "steps": 0, "reached": 0, "bumps": 0}
                             for n in self.scenarios}
        self.neurons = {}      # module -> [N, min, max] of neurons in use at episode ends
        self.weights = {}      # module -> [v_min, v_max, w_min, w_max]
        self.max_abs_p = 0.0
        self.max_abs_r_hat = 0.0
        self.reward_range = [math.inf, -math.inf]
        self.full_decodes = 0
        self.rss_samples = []  # (episode, steps, kB, max|v|, max|w|, neurons in use)
        self.w_trace = []      # (steps, {module: max|w|}) at each RSS sample
        self.wall = 0.0
        self._digest = None
        self._hook_decoders()

    # ------------------------------------------------------------------ hooks
    def _hook_decoders(self):
        """Feed every decode of every template into the episode's digest.

        The drivers' ``decode`` is wrapped on the instances (the agent is unchanged):
        so the digest holds the decodes of the end-of-episode learning step too, which
        ``run_episode``'s ``on_step`` does not see.
        """
        agent = self.agent
        for name, t in agent.templates.items():
            drv = t.driver
            inner = drv.decode
            n = t.config.shape.neurons

            def decode(raw, _inner=inner, _name=name, _n=n):
                res = _inner(raw)
                self._digest.add(agent.steps, SimpleNamespace(steps={_name: res}))
                if res.full:
                    self.full_decodes += 1
                if not 0 <= res.used <= _n or any(not 0 <= j < _n for j in res.active) \
                        or not all(x is None or 0 <= x < _n for x in (res.created, res.pruned)):
                    self._bad("out_of_range", f"episode {self.episodes}, module {_name}: "
                                              f"decode {res} outside N = {_n}")
                return res

            drv.decode = decode

    def _bad(self, kind, msg):
        """Count one failed check of ``kind`` (nonfinite, out_of_range, bound_exceeded)."""
        setattr(self, kind, getattr(self, kind) + 1)
        if getattr(self, "first_" + kind) is None:
            setattr(self, "first_" + kind, msg)

    def _on_step(self, info, d):
        isf = math.isfinite
        if not isf(d.y) or not -1.0 <= d.y <= 1.0:
            self._bad("nonfinite", f"episode {self.episodes} step {info.step}: y = {d.y}")
        for name, ms in d.steps.items():
            vals = (ms.y, ms.out, ms.p, ms.weight) + tuple(
                x for x in (ms.reward, ms.r_hat) if x is not None)
            if not all(isf(x) for x in vals):
                self._bad("nonfinite", f"episode {self.episodes} step {info.step}, module "
                                       f"{name}: y={ms.y} out={ms.out} p={ms.p} "
                                       f"reward={ms.reward} r_hat={ms.r_hat}")
                continue
            a = abs(ms.p)
            self.max_abs_p = max(self.max_abs_p, a)
            if ms.r_hat is not None:
                a = abs(ms.r_hat)
                self.max_abs_r_hat = max(self.max_abs_r_hat, a)

    # ------------------------------------------------------------------ episodes
    def _check_episode(self, res):
        k = self.episodes
        for name, r in res.rewards.items():
            if r:
                a = np.asarray(r, dtype=float)
                if not np.isfinite(a).all():
                    self._bad("nonfinite", f"episode {k}, module {name}: a reward is not finite")
                    continue
                self.reward_range[0] = min(self.reward_range[0], float(a.min()))
                self.reward_range[1] = max(self.reward_range[1], float(a.max()))
        over = []
        for name, t in self.agent.templates.items():
            v, w = t.critic.v, t.actor.w
            arrays = (v, w, t.critic.trace, t.actor.trace)
            if not all(np.isfinite(x).all() for x in arrays):
                self._bad("nonfinite", f"episode {k}, module {name}: a critic or actor "
                                       f"weight or trace is not finite")
                continue
            rng = self.weights.setdefault(name, [math.inf, -math.inf, math.inf, -math.inf])
            rng[0] = min(rng[0], float(v.min()))
            rng[1] = max(rng[1], float(v.max()))
            rng[2] = min(rng[2], float(w.min()))
            rng[3] = max(rng[3], float(w.max()))
            jv, jw = int(np.argmax(np.abs(v))), int(np.argmax(np.abs(w)))
            if abs(v[jv]) > self.v_bound:
                over.append(f"module {name}: critic v[{jv}] = {v[jv]:.4g}, bound {self.v_bound:g}")
            if abs(w[jw]) > self.w_bound:
                over.append(f"module {name}: actor w[{jw}] = {w[jw]:.4g}, bound {self.w_bound:g}")
            n = t.config.shape.neurons
            used = int(res.neurons[name])
            nr = self.neurons.setdefault(name, [n, used, used, used])
            nr[1], nr[2], nr[3] = min(nr[1], used), max(nr[2], used), used
            if not 0 <= used <= n:
                self._bad("out_of_range", f"episode {k}, module {name}: {used} neurons, N = {n}")
        if over:
            self._bad("bound_exceeded", f"episode {k} (after {self.steps:,d} steps of the "
                                        f"part): " + "; ".join(over))

    def run_episode(self, k):
        """Run episode ``k``; return its record."""
        name = self.scenarios[k % len(self.scenarios)]
        world = self.worlds[name]
        self._digest = DecoderDigest()
        res = run_episode(self.agent, world, root=task_root(self.agent, world.scenario.task),
                          learn=True, explore=True, rng=np.random.default_rng([self.seed, k]),
                          on_step=self._on_step)
        self._check_episode(res)
        m = res.metrics
        ps = self.per_scenario[name]
        ps["episodes"] += 1
        ps["steps"] += int(m.steps)
        ps["reached"] += bool(m.reached_goal)
        ps["bumps"] += int(m.bumps)
        self.decodes += self._digest.decodes
        return {"episode": k, "scenario": name, "steps": int(m.steps),
                "reached": bool(m.reached_goal), "decodes": self._digest.decodes,
                "decoder_sha256": self._digest.hexdigest(),
                "weights_sha256": weights_digest(self.agent)}

    def _sample_rss(self):
        """One sample: (episode, steps, RSS kB, max |v|, max |w|, neurons in use in all)."""
        ts = self.agent.templates
        mw = {n: float(np.abs(t.actor.w).max()) for n, t in ts.items()}
        self.rss_samples.append((self.episodes, self.steps, rss_kb(),
                                 max(float(np.abs(t.critic.v).max()) for t in ts.values()),
                                 max(mw.values()), sum(int(t.used) for t in ts.values())))
        self.w_trace.append((self.steps, mw))

    def run(self, *, until_steps=None, episodes=None, expected=None, stop_on_mismatch=True):
        """Run episodes 0, 1, ... until ``until_steps`` steps or ``episodes`` episodes.

        ``expected``: records of another run of the same sequence (its first episodes);
        each episode that has one is compared (steps, decodes and both digests); a
        mismatch is counted and, with ``stop_on_mismatch``, ends the run.
        """
        self._sample_rss()
        cyc0 = self.cycle_counter() if self.cycle_counter else None
        bus0 = self.bus_counter() if self.bus_counter else None
        t0 = time.perf_counter()
        try:
            self._loop(until_steps, episodes, expected, stop_on_mismatch, t0)
        finally:
            self.wall = time.perf_counter() - t0
            self._sample_rss()
            if self.cycle_counter:
                self.cycles = self.cycle_counter() - cyc0
            if self.bus_counter:
                self.bus_accesses = self.bus_counter() - bus0
        return self

    def _loop(self, until_steps, episodes, expected, stop_on_mismatch, t0):
        next_progress = self.progress_every
        k = 0
        while True:
            if until_steps is not None and self.steps >= until_steps:
                break
            if episodes is not None and k >= episodes:
                break
            rec = self.run_episode(k)
            self.episodes += 1
            self.steps += rec["steps"]
            if self.keep_records:
                self.records.append(rec)
            if expected is not None and k < len(expected):
                exp = expected[k]
                diff = [key for key in ("scenario", "steps", "decodes", "decoder_sha256",
                                        "weights_sha256") if rec[key] != exp[key]]
                if diff:
                    self.mismatches += 1
                    if self.first_mismatch is None:
                        self.first_mismatch = {"episode": k, "scenario": rec["scenario"],
                                               "fields": diff, "expected": exp, "got": rec}
                    self.log(f"[{self.label}] MISMATCH in episode {k} ({rec['scenario']}): "
                             f"{', '.join(diff)} differ")
                    if stop_on_mismatch:
                        break
            if self.episodes % self.rss_every == 0:
                self._sample_rss()
            if self.steps >= next_progress:
                while next_progress <= self.steps:
                    next_progress += self.progress_every
                el = time.perf_counter() - t0
                ts = self.agent.templates.values()
                mv = max(float(np.abs(t.critic.v).max()) for t in ts)
                mw = max(float(np.abs(t.actor.w).max()) for t in ts)
                self.log(f"[{self.label}] episode {self.episodes:6d}  steps {self.steps:9,d}  "
                         f"{self.steps / el:7.0f} steps/s  RSS {rss_kb() / 1024:7.1f} MB  "
                         f"max|v| {mv:.3f}  max|w| {mw:.1f}  mismatches {self.mismatches}  "
                         f"nonfinite {self.nonfinite}  out-of-range {self.out_of_range}  "
                         f"bound exceeded {self.bound_exceeded}")
            k += 1

    # ------------------------------------------------------------------ figures
    def actor_drift(self):
        """Per module: the largest |w| at the end, which neuron holds it (and its v and
        how often it was seen), and the slope of the module's largest |w| against the
        steps over the second half of the part (per 100,000 steps): ~0 for weights
        that stay bounded, a steady slope for a weight that keeps growing."""
        out = {}
        half = [(st, mw) for st, mw in self.w_trace if st >= self.steps / 2]
        for name, t in self.agent.templates.items():
            j = int(np.argmax(np.abs(t.actor.w)))
            d = {"max_abs_w_end": float(abs(t.actor.w[j])), "neuron": j,
                 "w": float(t.actor.w[j]), "v": float(t.critic.v[j]),
                 # weights held at the actor's limit (actor_limit; 0: none)
                 "at_limit": int(np.sum(np.abs(t.actor.w) >= t.actor.limit))
                 if t.actor.limit else 0}
            if len(half) >= 3:
                x = np.array([st for st, _ in half], dtype=float)
                y = np.array([mw[name] for _, mw in half])
                if np.ptp(x) > 0:
                    d["slope_per_100k_steps"] = round(float(np.polyfit(x, y, 1)[0]) * 1e5, 2)
            out[name] = d
        return out

    def summary(self):
        rss = [x[2] for x in self.rss_samples]
        # Growth after the warm-up: from the first sample after the first interval.
        warm = [x[2] for x in self.rss_samples if x[0] >= self.rss_every] or rss
        # Flatness: the samples of the second half of the steps, against the first.
        first = [x[2] for x in self.rss_samples if x[1] < self.steps / 2] or rss
        second = [x for x in self.rss_samples if x[1] >= self.steps / 2]
        slope = None
        if len(second) >= 3 and np.ptp([x[1] for x in second]) > 0:
            slope = round(float(np.polyfit([x[1] for x in second], [x[2] for x in second],
                                           1)[0]) * 1e5, 1)
        out = {
            "part": self.label, "seed": self.seed, "scenarios": list(self.scenarios),
            "episodes": self.episodes, "steps": self.steps, "decodes": self.decodes,
            "wall_s": round(self.wall, 2),
            "steps_per_s": round(self.steps / self.wall, 1) if self.wall > 0 else None,
            "rss_start_kb": rss[0], "rss_end_kb": rss[-1], "rss_max_kb": max(rss),
            "rss_min_kb": min(rss), "rss_after_warmup_kb": warm[0],
            "rss_growth_after_warmup_kb": rss[-1] - warm[0],
            "rss_max_first_half_kb": max(first),
            "rss_max_second_half_kb": max(x[2] for x in second) if second else None,
            "rss_slope_second_half_kb_per_100k_steps": slope,
            "rss_peak_vmhwm_kb": peak_rss_kb(), "rss_samples": len(rss),
            "rss_every_episodes": self.rss_every,
            "rss_trace_fields": ["episode", "steps", "rss_kb", "max_abs_v", "max_abs_w",
                                 "neurons_in_use"],
            "rss_trace": self.rss_samples,
            "mismatches": self.mismatches, "first_mismatch": self.first_mismatch,
            "nonfinite": self.nonfinite, "first_nonfinite": self.first_nonfinite,
            "out_of_range": self.out_of_range, "first_out_of_range": self.first_out_of_range,
            "bound_exceeded": self.bound_exceeded,
            "first_bound_exceeded": self.first_bound_exceeded,
            "v_bound": self.v_bound, "w_bound": self.w_bound,
            "per_scenario": {n: {**ps, "reached_rate": round(ps["reached"] / ps["episodes"], 4)
                                 if ps["episodes"] else None}
                             for n, ps in self.per_scenario.items()},
            "neurons": {n: {"N": v[0], "min": v[1], "max": v[2], "end": v[3]}
                        for n, v in self.neurons.items()},
            "weights": {n: {"v_min": v[0], "v_max": v[1], "w_min": v[2], "w_max": v[3]}
                        for n, v in self.weights.items()},
            "actor_drift": self.actor_drift(),
            "max_abs_p": self.max_abs_p, "max_abs_r_hat": self.max_abs_r_hat,
            "reward_range": self.reward_range if self.reward_range[0] <= self.reward_range[1]
            else None,
            "full_decodes": self.full_decodes,
        }
        if self.cycle_counter:
            out["cycles_per_step"] = round(self.cycles / max(1, self.steps), 1)
        if self.bus_counter:
            out["bus_accesses_per_step"] = round(self.bus_accesses / max(1, self.steps), 1)
        return out


def fresh_model_agent(seed):
    """A fresh agent on the golden model, its exploration seeded as ``mba train`` does."""
    from firmware.config import AgentConfig
    from sim.cosim.backends import make_agent
    return make_agent("model", AgentConfig().with_seed(seed))


# ---------------------------------------------------------------------- verilator part
def run_verilator(expected, expected_state, args, log):
    """Part 2: ``expected``'s episodes in one cocotb simulation; its summary dict."""
    from firmware.config import AgentConfig
    from hdl.flow.verilog import write_coprocessor_verilog
    from sim.cosim import runner
    from sim.loop import agent_shapes
    shapes = agent_shapes(AgentConfig().with_seed(args.seed))
    root = Path(args.build_dir)
    name = "soak-cl-" + hashlib.sha256(
        "-".join(runner.shape_id(p) for p in shapes).encode()).hexdigest()[:12]
    t = time.perf_counter()
    built = runner.build(shapes[0], "verilator", build_root=root, toplevel="mba_coprocessor",
                         name=name, hdl_clock=True,
                         verilog_fn=lambda p: write_coprocessor_verilog(
                             p, shapes, name="mba_coprocessor"))
    build_s = time.perf_counter() - t
    log(f"[verilator] built in {build_s:.1f} s: {built.build_dir}")
    job = root / f"{name}-job.json"
    out = root / f"{name}-out.json"
    if out.exists():
        out.unlink()
    job.write_text(json.dumps({
        "seed": args.seed, "scenarios": list(SCENARIOS), "expected": expected,
        "v_bound": args.v_bound, "w_bound": args.w_bound, "rss_every": args.rss_every,
        "progress_every": args.progress_every, "out": str(out),
        "expected_state_sha256": expected_state}))
    t = time.perf_counter()
    try:
        runner.run(built, "tb_closed_loop", test_dir=HERE,
                   extra_env={JOB_ENV: str(job), **runner.JOB_LOG_ENV})
    except SystemExit as exc:
        log(f"[verilator] the simulation exited with {exc.code}")
    sim_s = time.perf_counter() - t
    if not out.exists():
        return {"part": "verilator", "episodes": 0, "steps": 0, "mismatches": 1,
                "first_mismatch": "the simulation did not finish (its log is above)",
                "build_s": round(build_s, 1), "simulation_s": round(sim_s, 1)}
    s = json.loads(out.read_text())
    s["build_s"] = round(build_s, 1)
    s["simulation_s"] = round(sim_s, 1)
    return s


# ---------------------------------------------------------------------- report
def _mb(kb):
    return "-" if kb is None else f"{kb / 1024:.1f}"


def print_report(parts):
    print()
    head = (f"{'part':20s} {'episodes':>8s} {'steps':>10s} {'wall s':>8s} {'steps/s':>8s} "
            f"{'RSS start':>9s} {'end':>7s} {'max':>7s} {'growth':>7s} {'mism.':>5s} "
            f"{'nonfin.':>7s} {'range':>5s} {'bound':>5s}")
    print(head)
    print("-" * len(head))
    for p in parts:
        print(f"{p['part']:20s} {p.get('episodes', 0):>8,d} {p.get('steps', 0):>10,d} "
              f"{p.get('wall_s', 0):>8.1f} {p.get('steps_per_s') or 0:>8.0f} "
              f"{_mb(p.get('rss_start_kb')):>9s} {_mb(p.get('rss_end_kb')):>7s} "
              f"{_mb(p.get('rss_max_kb')):>7s} {_mb(p.get('rss_growth_after_warmup_kb')):>7s} "
              f"{p.get('mismatches', 0):>5d} {p.get('nonfinite', 0):>7d} "
              f"{p.get('out_of_range', 0):>5d} {p.get('bound_exceeded', 0):>5d}")
    print("(RSS in MB of the process running the loop; growth: end minus the first sample "
          "after the warm-up interval;\n mism.: episodes whose digests differ; nonfin.: values "
          "not finite; range: decoder outputs or\n neuron counts outside N; bound: episodes "
          "ending with a weight above --v-bound / --w-bound)")
    print()
    print(f"{'part':20s} " + " ".join(f"{n:>22s}" for n in SCENARIOS))
    for p in parts:
        ps = p.get("per_scenario")
        if not ps:
            continue
        cells = []
        for n in SCENARIOS:
            c = ps.get(n, {})
            e = c.get("episodes", 0)
            cells.append(f"{c.get('reached', 0):>5d}/{e:<5d} {100 * c['reached'] / e:5.1f}%  "
                         if e else f"{'-':>22s}")
        print(f"{p['part']:20s} " + " ".join(f"{x:>22s}" for x in cells))
    print("(reached the goal / episodes per scenario)")
    print()
    print(f"{'part':20s} {'module':17s} {'neurons end (min-max)/N':>24s} {'v min':>9s} "
          f"{'v max':>9s} {'w min':>9s} {'w max':>9s}")
    for p in parts:
        for mod, nr in (p.get("neurons") or {}).items():
            w = p["weights"].get(mod, {})
            cell = f"{nr['end']} ({nr['min']}-{nr['max']})/{nr['N']}"
            print(f"{p['part']:20s} {mod:17s} {cell:>24s} "
                  f"{w.get('v_min', math.nan):>9.3f} {w.get('v_max', math.nan):>9.3f} "
                  f"{w.get('w_min', math.nan):>9.2f} {w.get('w_max', math.nan):>9.2f}")
    print("(weights: their least and greatest values at the episodes' ends over the part)")
    print()
    for p in parts:
        tr = p.get("rss_trace")
        if not tr:
            continue
        picks = sorted({0, len(tr) // 4, len(tr) // 2, 3 * len(tr) // 4, len(tr) - 1})
        print(f"{p['part']}: over the run (episode: RSS MB, max|v|, max|w|, neurons in use) "
              + "; ".join(f"{tr[i][0]}: {tr[i][2] / 1024:.1f}, {tr[i][3]:.2f}, {tr[i][4]:.1f}, "
                          f"{tr[i][5]}" for i in picks))
    print()
    for p in parts:
        if "max_abs_p" in p:
            if p.get("rss_max_second_half_kb") is not None:
                print(f"{p['part']}: RSS max over the first half of the steps "
                      f"{_mb(p['rss_max_first_half_kb'])} MB, over the second half "
                      f"{_mb(p['rss_max_second_half_kb'])} MB, trend over the second half "
                      f"{p['rss_slope_second_half_kb_per_100k_steps']} kB per 100k steps "
                      f"({p['rss_samples']} samples)")
            extra = ""
            if "cycles_per_step" in p:
                extra = (f", {p['cycles_per_step']} cycles/step, "
                         f"{p.get('bus_accesses_per_step')} bus accesses/step")
            print(f"{p['part']}: max |p| {p['max_abs_p']:.3f}, max |r_hat| "
                  f"{p['max_abs_r_hat']:.3f}, rewards in {p['reward_range']}, "
                  f"{p['decodes']:,d} decodes ({p['full_decodes']:,d} with the memory full), "
                  f"peak RSS (VmHWM) {_mb(p.get('rss_peak_vmhwm_kb'))} MB{extra}")
        if p.get("first_mismatch"):
            print(f"{p['part']}: first mismatch: {json.dumps(p['first_mismatch'])}")
        for mod, d in (p.get("actor_drift") or {}).items():
            if d.get("max_abs_w_end", 0) > p.get("w_bound", math.inf) / 10:
                print(f"{p['part']}: actor drift: {mod} max|w| {d['max_abs_w_end']:.1f} at neuron "
                      f"{d['neuron']} (w {d['w']:.1f}, v {d['v']:.3f}), slope over the second "
                      f"half {d.get('slope_per_100k_steps', float('nan')):+.1f} per 100k steps, "
                      f"{d.get('at_limit', 0)} weight(s) at the actor limit")
        for key in ("first_nonfinite", "first_out_of_range", "first_bound_exceeded"):
            if p.get(key):
                print(f"{p['part']}: {key.replace('_', ' ')}: {p[key]}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model-steps", type=int, default=1_000_000,
                    help="steps of the model soak (part 3; 0: skip it)")
    ap.add_argument("--verilator-steps", type=int, default=100_000,
                    help="steps of the lockstep (parts 1 and 2; 0: skip them)")
    ap.add_argument("--seed", type=int, default=0,
                    help="seeds the worlds (default_rng([seed, k])) and the agent's noise")
    ap.add_argument("--json", default=None, metavar="OUT", help="write the figures here")
    ap.add_argument("--build-dir", default=DEFAULT_BUILD_DIR,
                    help=f"the Verilator build, reused across runs (default {DEFAULT_BUILD_DIR})")
    ap.add_argument("--rss-every", type=int, default=10, help="RSS sample every N episodes")
    ap.add_argument("--progress-every", type=int, default=50_000,
                    help="a progress line every N steps")
    ap.add_argument("--v-bound", type=float, default=10.0,
                    help="a critic weight |v| above this is divergence (rewards are in "
                         "[-1, 0], so the returns p estimates lie in [-1/(1 - discount), 0])")
    ap.add_argument("--w-bound", type=float, default=1e3,
                    help="an actor weight |w| above this is divergence (inf: report only)")
    args = ap.parse_args(argv)
    if not str(Path(args.build_dir).resolve()).startswith("/tmp"):
        print(f"note: --build-dir {args.build_dir} is not under /tmp", file=sys.stderr)

    def log(msg):
        print(msg, flush=True)

    started = datetime.datetime.now().astimezone()
    t_all = time.perf_counter()
    parts = []
    lockstep = None
    ref_records = []
    if args.verilator_steps > 0:
        log(f"[lockstep-model] {args.verilator_steps:,d} steps on the model (reference)")
        ref_agent = fresh_model_agent(args.seed)
        ref = Soak(ref_agent, args.seed, label="lockstep-model", keep_records=True,
                   v_bound=args.v_bound, w_bound=args.w_bound, rss_every=args.rss_every,
                   progress_every=args.progress_every, log=log)
        ref.run(until_steps=args.verilator_steps)
        ref_records = ref.records
        ref_state = state_digest(ref_agent)
        parts.append(ref.summary())
        del ref, ref_agent
        log(f"[verilator] {len(ref_records)} episodes ({parts[-1]['steps']:,d} steps) "
            f"in one simulation")
        ver = run_verilator(ref_records, ref_state, args, log)
        ver["part"] = "verilator"
        parts.append(ver)
        lockstep = {"episodes_compared": ver.get("episodes", 0),
                    "episodes_expected": len(ref_records),
                    "steps_compared": ver.get("steps", 0),
                    "mismatches": ver.get("mismatches", 0),
                    "first_mismatch": ver.get("first_mismatch"),
                    "final_state_equal": ver.get("final_state_equal")}
    if args.model_steps > 0:
        log(f"[model] {args.model_steps:,d} steps on the model")
        agent = fresh_model_agent(args.seed)
        soak = Soak(agent, args.seed, label="model", v_bound=args.v_bound,
                    w_bound=args.w_bound, rss_every=args.rss_every,
                    progress_every=args.progress_every, log=log)
        # Its first episodes repeat the reference's: counted, not stopping the soak.
        soak.run(until_steps=args.model_steps, expected=ref_records or None,
                 stop_on_mismatch=False)
        s = soak.summary()
        s["episodes_repeating_reference"] = min(len(ref_records), soak.episodes)
        parts.append(s)
    wall = time.perf_counter() - t_all
    print_report(parts)
    if lockstep is not None:
        print(f"\nlockstep: {lockstep['episodes_compared']}/{lockstep['episodes_expected']} "
              f"episodes ({lockstep['steps_compared']:,d} steps) compared, "
              f"{lockstep['mismatches']} mismatches, final agent state equal: "
              f"{lockstep['final_state_equal']}")
    print(f"total wall time {wall:.0f} s")
    failed = []
    want = {"lockstep-model": args.verilator_steps, "verilator": args.verilator_steps,
            "model": args.model_steps}
    for p in parts:
        for key in ("mismatches", "nonfinite", "out_of_range", "bound_exceeded"):
            if p.get(key):
                failed.append(f"{p['part']}: {key} {p[key]}")
        if p.get("error"):
            failed.append(f"{p['part']}: the firmware raised")
        if p.get("steps", 0) < want.get(p["part"], 0):
            failed.append(f"{p['part']}: {p.get('steps', 0):,d} steps of {want[p['part']]:,d}")
    if lockstep is not None and lockstep["final_state_equal"] is not True:
        failed.append("verilator: the final agent state was not compared equal")
    ok = not failed
    if args.json:
        doc = {"date": started.isoformat(timespec="seconds"),
               "command": " ".join(shlex.quote(a) for a in [sys.executable, *sys.argv]),
               "host": {"machine": platform.machine(), "cpus": os.cpu_count(),
                        "python": platform.python_version()},
               "seed": args.seed, "scenarios": list(SCENARIOS),
               "model_steps": args.model_steps, "verilator_steps": args.verilator_steps,
               "learning": True, "exploration": True, "start_jitter": list(DEFAULT_JITTER),
               "v_bound": args.v_bound, "w_bound": args.w_bound,
               "wall_s": round(wall, 1), "ok": ok, "failed": failed, "lockstep": lockstep,
               "parts": parts}
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(doc, indent=1) + "\n")
        print(f"wrote {args.json}")
    print("OK" if ok else "FAILED: " + "; ".join(failed))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
