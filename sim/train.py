"""Training: episodes of a scenario in the closed loop, then a checkpoint.

``mba train --scenario NAME|FILE --episodes N --out CKPT [--seed S] [--checkpoint CKPT]``
is :func:`train` plus a progress bar. Episode k of a run with seed S starts from the
world generator ``default_rng([S, k])`` (start jitter, sensor noise), and k goes on
counting from a checkpoint's episodes, so training N episodes and then M more from the
checkpoint gives exactly the agent that N + M episodes in one go give.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from hdl.contract.errors import MbaError
from firmware.checkpoint import Checkpoint, load_checkpoint, restore, save_checkpoint
from firmware.config import AgentConfig, load_config
from .cosim.backends import make_agent
from .loop import agent_modules, run_episode, task_root

__all__ = ["train", "TrainResult", "DEFAULT_JITTER"]

#: Start perturbation of every training episode: +-15 cm in x and y, +-8 degrees.
DEFAULT_JITTER = (15.0, 8.0)


@dataclass
class TrainResult:
    """The trained agent and what each episode did.

    ``history`` holds one dict per episode of this run (``episode``, ``scenario``,
    ``reached``, ``steps``, ``bumps``, ``mean_reward``, ``agreement``); ``info`` is what
    the checkpoint records (all episodes so far, the seed).
    """

    agent: object
    history: list
    info: dict
    seconds: float
    steps: int
    results: list = field(default_factory=list, repr=False)


def _summary(k, scenario, res):
    m = res.metrics
    return {"episode": k, "scenario": scenario, "reached": bool(m.reached_goal),
            "steps": int(m.steps), "bumps": int(m.bumps),
            "mean_reward": res.mean_reward(),
            "agreement": {n: a for n, a in res.agreement.items() if a is not None}}


def train(scenario, episodes, *, seed=None, config=None, checkpoint=None, backend="model",
          modules=None, bump_mode=None, max_steps=None, start_jitter=DEFAULT_JITTER,
          noise_sigma=None, dropout=None, root=None, explore=True, progress=False,
          keep_results=False, out=None, decoder=None):
    """Train an agent for ``episodes`` episodes of ``scenario``.

    Parameters
    ----------
    scenario : str, path or Scenario, or a list of them
        A list is a mix: episode k plays scenario number ``k mod len(list)``.
    episodes : int
    seed : int, optional
        Seeds the agent's exploration noise (a fresh agent) and the worlds; default
        0, or the checkpoint's.
    config : AgentConfig or path, optional
        Default: the built-in defaults, or the checkpoint's configuration. Given with
        a checkpoint, it must have the checkpoint's decoder shapes; its other values
        (rates, noise, thresholds) apply from now on.
    checkpoint : path or Checkpoint, optional
        Resume from it: decoder tables and registers, weights, noise generators.
    backend : {"model", "amaranth"}
    modules : str, path, Declaration or sequence of Primitive / Composition, optional
        The agent (``--agent``): a built-in declaration's name, a declaration file, a
        :class:`~firmware.declaration.Declaration`, or Python declarations. Default:
        the checkpoint's declaration, else the paper's (``firmware/agents/mba.toml``).
    bump_mode, max_steps, noise_sigma, dropout, start_jitter
        World options (default: the scenario's, and :data:`DEFAULT_JITTER`).
    root : str, optional
        The driving module (default: from the scenario's task).
    progress : bool
        Show a tqdm progress bar on stderr.
    out : path, optional
        Write the checkpoint here at the end (also after Ctrl-C, with the episodes
        finished so far).
    decoder : str, optional
        ``"grid:G"``: fixed-grid decoders in place of ARM (model backend, a baseline;
        :func:`sim.cosim.backends.parse_decoder`). Recorded in the checkpoint's info.

    Returns
    -------
    TrainResult
    """
    from .world.scenario import load_scenario
    from .world.sensors import SensorParams
    from .world.world import World

    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 0:
        raise MbaError(f"--episodes {episodes!r} is not allowed; allowed: an integer >= 0")
    mix = list(scenario) if isinstance(scenario, (list, tuple)) else [scenario]
    if not mix:
        raise MbaError("train: no scenario given; allowed: one scenario or a list of them")
    mix = [load_scenario(x) for x in mix]
    sc = mix[0]
    ck = None
    if checkpoint is not None:
        ck = checkpoint if isinstance(checkpoint, Checkpoint) else load_checkpoint(checkpoint)
    if config is not None and not isinstance(config, AgentConfig):
        config = load_config(config)
    if config is None:
        config = ck.config if ck is not None else AgentConfig()
    done_before = int(ck.info.get("episodes", 0)) if ck is not None else 0
    if seed is None:
        seed = int(ck.info.get("seed", config.seed)) if ck is not None else config.seed
    if ck is None:
        config = config.with_seed(seed)
    if ck is not None and decoder is None:
        decoder = ck.info.get("decoder")
    agent = make_agent(backend, config, agent_modules(modules, ck), decoder=decoder)
    if ck is not None:
        restore(agent, ck)
        if config is not ck.config:
            agent.apply_fixed_registers()   # the new T_min, Pr_min, rates; T_ini, LFSR kept
    roots = [root or task_root(agent, x.task) for x in mix]
    for x, r in zip(mix, roots):
        if r not in agent.by_name:
            raise MbaError(f"scenario {x.name}: its task needs module {r!r}, which this agent "
                           f"does not have")

    def make_world(x):
        sensors = SensorParams(noise_sigma=x.noise_sigma if noise_sigma is None else noise_sigma,
                               dropout=x.dropout if dropout is None else dropout)
        return World(x, seed=seed, bump_mode=bump_mode, max_steps=max_steps, sensors=sensors,
                     start_jitter=start_jitter)

    worlds = {}
    history = list(ck.info.get("history", [])) if ck is not None else []
    new, results = [], []
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=episodes, unit="ep", desc=f"train {sc.name}", dynamic_ncols=True)
    t0 = time.perf_counter()
    steps = 0
    recent = []
    finished = 0

    def info():
        out = {"episodes": done_before + finished, "seed": seed,
               "history": history + new, "backend": backend}
        if decoder not in (None, "arm"):
            out["decoder"] = decoder
        return out

    try:
        for i in range(episodes):
            k = done_before + i
            m = k % len(mix)              # a mix of scenarios: episode k plays number k mod M
            if m not in worlds:
                worlds[m] = make_world(mix[m])
            res = run_episode(agent, worlds[m], root=roots[m], explore=explore,
                              rng=np.random.default_rng([seed, k]))
            finished += 1
            steps += res.metrics.steps
            new.append(_summary(k, mix[m].name, res))
            if keep_results:
                results.append(res)
            recent = (recent + [res.metrics.reached_goal])[-20:]
            if bar is not None:
                bar.set_postfix(reached=f"{sum(recent)}/{len(recent)}", steps=res.metrics.steps,
                                bumps=res.metrics.bumps, refresh=False)
                bar.update(1)
    except KeyboardInterrupt:
        if bar is not None:
            bar.close()
        if out is not None and finished:
            save_checkpoint(out, agent, info())
        raise
    if bar is not None:
        bar.close()
    if out is not None:
        save_checkpoint(out, agent, info())
    return TrainResult(agent, new, info(), time.perf_counter() - t0, steps, results)
