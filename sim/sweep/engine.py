"""Running a sweep on Dask: ``mba sweep`` (:func:`run_sweep`).

Every run of the sweep (:meth:`~.spec.Sweep.runs`) is a Dask task (:func:`evaluate_run`)
that depends on its training's task (:func:`train_run`, shared by the runs that need
the same agent, and going on from the next shorter training of the same key) and, for
a family of generated maps, on the maps' tasks (:func:`make_map`). Without a scheduler
address the tasks go to a ``distributed.LocalCluster`` of ``workers`` processes (one
thread each); with one, to that cluster's workers (``dask scheduler`` and ``dask
worker``: every worker needs this package installed, nothing else; the scenarios,
configurations and checkpoints travel with the tasks, and only this process writes
files).

Outputs, in ``out`` (only this process writes them, each atomically):

``sweep.json``            the sweep's digest and source: a directory holds one sweep
``sweep.toml``            the sweep file as it was given
``checkpoints/K-eE.npz``  each training (key K, E episodes) when it ends, with its
                          seconds in ``K-eE.json``: a rerun reuses it
``RUN/records.csv``       the run's protocol records (``sim.evaluate.RECORD_FIELDS``)
``RUN/run.json``          its parameters, neurons per module, seconds; written last,
                          so a run is complete exactly when it exists
``RUN/failed.json``       the error of a run that failed (a rerun tries it again)
``runs.*``, ``points.*``, ``episodes.csv``, ``plots/``  the tables and plots
                          (:mod:`.report`), written at the end (also after Ctrl-C)

A run's records depend only on its parameters and seeds, never on the worker or the
order; timings are kept apart (``run.json``).
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import time
import traceback
from dataclasses import replace
from pathlib import Path

from firmware.checkpoint import load_checkpoint, save_checkpoint
from hdl.contract.errors import MbaError
from hdl.contract.fileio import atomic_write_text
from ..evaluate import (evaluate_reference, evaluate_starts, neurons_by_module, records_csv,
                        train_agent)
from ..maps import generate_feasible
from .report import run_done, write_report

__all__ = ["run_sweep", "evaluate_run", "train_run", "make_map", "SweepResult",
           "code_digest"]

SWEEP_JSON = "sweep.json"


# ---------------------------------------------------------------------------- tasks
def make_map(family, seed):
    """Generated map ``seed`` of ``family``, checked feasible (``sim/maps.py``)."""
    return generate_feasible(family, seed)[0]


def _checkpoint(node):
    """A training node's checkpoint: a task's ``(checkpoint, seconds)`` or one read
    from its file."""
    return node[0] if isinstance(node, tuple) else node


def train_run(scenarios, episodes, seed, decoder, config, protocol, previous=None,
              agent=None):
    """Train ``episodes`` episodes (more, from ``previous``) of the ``agent``
    declaration; ``(checkpoint, seconds)``."""
    t0 = time.perf_counter()
    previous = None if previous is None else _checkpoint(previous)
    mix = list(scenarios) if len(scenarios) > 1 else scenarios[0]
    _, ck = train_agent(mix, episodes, seed, decoder, protocol,
                        config if previous is None else None, checkpoint=previous,
                        agent=agent)
    return ck, time.perf_counter() - t0


def evaluate_run(run, checkpoint, scenarios, protocol, learning, starts, build_root=None):
    """Evaluate one run's agent under the protocol on each of ``scenarios`` (one, or a
    family's test maps): ``starts`` starts each, for each learning mode.

    Returns
    -------
    dict
        ``records`` (in the order learning mode, scenario, start), ``neurons`` (per
        module, the trained agent's) and ``seconds``.
    """
    t0 = time.perf_counter()
    checkpoint = None if checkpoint is None else _checkpoint(checkpoint)
    recs = []
    if run["policy"] == "reference":
        drives = [r for sc in scenarios
                  for r in evaluate_reference(sc, run["seed"], protocol, starts=starts)]
        recs = [r for learn in learning for r in drives if r["learning"] == learn]
        neurons = {}
    else:
        cases = [(sc, run["seed"], j, learn) for learn in learning for sc in scenarios
                 for j in range(starts)]
        recs = evaluate_starts(checkpoint, cases, protocol, policy=run["policy"],
                               backend=run["backend"], build_root=build_root)
        neurons = neurons_by_module(checkpoint)
    return {"records": recs, "neurons": neurons, "seconds": time.perf_counter() - t0}


# ---------------------------------------------------------------------------- files
def code_digest():
    """A digest of this package's source (``hdl``, ``firmware``, ``sim``): the code a
    sweep's results were made with."""
    h = hashlib.sha256()
    root = Path(__file__).resolve().parents[2]
    for pkg in ("hdl", "firmware", "sim"):
        for f in sorted((root / pkg).rglob("*.py")):
            h.update(str(f.relative_to(root)).encode() + b"\0" + f.read_bytes())
    return h.hexdigest()[:16]


def _check_dir(out, sweep):
    """Whether ``out`` may take ``sweep``'s results (nothing is written): ``None`` for
    a new or empty directory, else what its ``sweep.json`` holds."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise MbaError(f"--out {out} is a file; allowed: a directory (new, or one of this "
                       "same sweep)")
    marker = out / SWEEP_JSON
    if marker.is_file():
        try:
            held = json.loads(marker.read_text())
            digest = held["digest"]
        except (OSError, ValueError, KeyError, TypeError, UnicodeDecodeError):
            raise MbaError(f"--out {out}: {SWEEP_JSON} there is unreadable; allowed: a "
                           "directory written by mba sweep, or a new one") from None
        if digest != sweep.digest:
            raise MbaError(f"--out {out} holds the results of sweep {digest} "
                           f"({held.get('source', '?')}), not of this one ({sweep.digest}, "
                           f"{sweep.source}); allowed: that same sweep, or a new directory")
        return held
    if out.is_dir() and any(out.iterdir()):
        raise MbaError(f"--out {out} is not empty and holds no {SWEEP_JSON}; allowed: a new "
                       "or empty directory, or one of this same sweep")
    return None


def _mark(out, sweep, code, runs):
    """Claim ``out`` for ``sweep``: ``sweep.json`` first, then the file's text."""
    out = Path(out)
    atomic_write_text(out / SWEEP_JSON, json.dumps({
        "digest": sweep.digest, "source": sweep.source, "description": sweep.description,
        "runs": runs, "code": code}, indent=1) + "\n")
    atomic_write_text(out / "sweep.toml", sweep.text)


class SweepResult:
    """What :func:`run_sweep` did: ``runs`` (all), ``skipped`` (complete before),
    ``done`` and ``failed`` (run ids of this call), ``seconds`` (in all) and
    ``cluster_s`` (of them, until the cluster was ready)."""

    def __init__(self, runs, skipped):
        self.runs, self.skipped = runs, skipped
        self.done, self.failed = [], []
        self.seconds = self.cluster_s = 0.0

    def line(self):
        return (f"{len(self.skipped) + len(self.done)} of {len(self.runs)} runs complete "
                f"({len(self.skipped)} from before, {len(self.done)} now, "
                f"{len(self.failed)} failed) in {self.seconds:.0f} s")


# ---------------------------------------------------------------------------- engine
CLUSTER_ATTEMPTS = 3


def _client(scheduler, workers, log):
    import logging

    from distributed import Client, LocalCluster
    if scheduler is not None:
        try:
            return Client(scheduler, timeout="20s"), None
        except (OSError, ValueError, TypeError) as exc:
            raise MbaError(f"--scheduler {scheduler}: cannot connect ({exc}); allowed: the "
                           "address of a running dask scheduler, e.g. tcp://host:8786") from None
    # On a loaded machine distributed can fail to start its IO-loop thread within its own
    # fixed 10 s (an AssertionError in LoopRunner, seen in CI) or a worker within its
    # timeout: nothing has run yet, so try again before giving up.
    for attempt in range(1, CLUSTER_ATTEMPTS + 1):
        try:
            # No dashboard; the scheduler's HTTP routes on a free port (not 8787, which
            # another sweep's cluster may hold).
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None, silence_logs=logging.CRITICAL,
                                   scheduler_kwargs={"dashboard_address": ":0"})
            return Client(cluster), cluster
        except Exception as exc:    # noqa: BLE001 - distributed raises several kinds
            failure = f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
            if attempt < CLUSTER_ATTEMPTS:
                log(f"warning: the local cluster did not start ({failure}); trying again")
    raise MbaError(f"a local Dask cluster of {workers} workers did not start in "
                   f"{CLUSTER_ATTEMPTS} attempts (last: {failure}); allowed: fewer --workers, "
                   "or --scheduler ADDRESS of a running cluster")


def run_sweep(sweep, out, *, scheduler=None, workers=None, progress=None,
              evaluate=evaluate_run, log=None):
    """Run every incomplete run of ``sweep``, writing into ``out`` (module docstring).

    Parameters
    ----------
    sweep : Sweep
    out : path
    scheduler : str, optional
        A Dask scheduler's address; default a LocalCluster of ``workers`` processes
        (default: the machine's cores).
    progress : bool, optional
        A progress bar (default: when stderr is a terminal; else a line per run).
    evaluate : callable
        The run task (:func:`evaluate_run`; the engine's overhead bench swaps it).

    Returns
    -------
    SweepResult
    """
    out = Path(out)
    log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):
        raise MbaError(f"--workers {workers!r} is not allowed; allowed: an integer >= 1")
    workers = workers or os.cpu_count() or 1
    held = _check_dir(out, sweep)
    code = code_digest()
    if held is not None and held.get("code") not in (None, code):
        log(f"warning: the runs in {out} so far were made by other code ({held['code']}); "
            f"the rest will be made by this code ({code})")
    runs = sweep.runs()
    skipped = [r.id for r in runs if run_done(out, r.id)]
    done_before = set(skipped)
    todo = [r for r in runs if r.id not in done_before]
    result = SweepResult(runs, skipped)
    where = scheduler or f"a local cluster of {workers} worker{'s' * (workers > 1)}"
    log(f"sweep {sweep.name} ({sweep.digest}): {len(runs)} runs, {len(skipped)} complete "
        f"before, {len(todo)} to run on {where}")
    t0 = time.perf_counter()
    try:
        if todo:
            client, cluster = _client(scheduler, workers, log)
            result.cluster_s = time.perf_counter() - t0
            if held is None:
                _mark(out, sweep, code, len(runs))
            _run(sweep, out, runs, todo, result, client, cluster, progress, evaluate, log)
        elif held is None:
            _mark(out, sweep, code, len(runs))
    except KeyboardInterrupt:
        result.seconds = time.perf_counter() - t0
        log(f"interrupted: {result.line()}; run the same command again to finish")
        if (out / SWEEP_JSON).is_file():
            write_report(out, sweep)
        raise
    result.seconds = time.perf_counter() - t0
    write_report(out, sweep)
    log(f"sweep {sweep.name}: {result.line()}; tables and plots in {out}")
    return result


def _run(sweep, out, runs, todo, result, client, cluster, progress, evaluate, log):
    from distributed import as_completed
    try:
        graph = _Graph(sweep, out, client, runs)
        futures = {}
        for run in todo:
            futures[graph.run(run, evaluate)] = run
        bar = None
        if progress is None:
            progress = sys.stderr.isatty()
        if progress:
            from tqdm import tqdm
            bar = tqdm(total=len(todo), unit="run", desc=f"sweep {sweep.name}",
                       dynamic_ncols=True)
        pending = list(futures) + list(graph.trainings)
        n = 0
        for fut in as_completed(pending):
            if fut in graph.trainings:
                graph.trained(fut)
                continue
            run = futures[fut]
            n += 1
            try:
                res = fut.result()
            except Exception as exc:  # noqa: BLE001 - the run's own failure, or its worker died
                _failed(out, run, exc)
                result.failed.append(run.id)
                log(f"[{n}/{len(todo)}] {run.id} FAILED: {type(exc).__name__}: "
                    f"{str(exc).splitlines()[0] if str(exc) else ''}")
            else:
                _write_run(out, sweep, run, res, graph.train_seconds(run))
                result.done.append(run.id)
                if bar is None:
                    recs = res["records"]
                    log(f"[{n}/{len(todo)}] {run.id}: reached {sum(r['reached'] for r in recs)}"
                        f"/{len(recs)} ({res['seconds']:.1f} s)")
            if bar is not None:
                bar.update(1)
            fut.release()
        if bar is not None:
            bar.close()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


class _Graph:
    """The sweep's tasks: maps, trainings (shared, chained), runs."""

    def __init__(self, sweep, out, client, runs):
        self.sweep, self.out, self.client = sweep, Path(out), client
        self.maps = {}
        self.nodes = {}             # training id -> future or Checkpoint
        self.trainings = {}         # future -> (Training, previous id)
        self.seconds = {}           # training id -> cumulative training seconds
        self.scenarios = {}
        self.chains = sweep.chains(runs)

    def _map(self, family, seed):
        key = (family, seed)
        if key not in self.maps:
            self.maps[key] = self.client.submit(make_map, family, seed,
                                                key=f"map-{family}-{seed}")
        return self.maps[key]

    def _scenarios(self, entry, which):
        if entry.kind == "family":
            seeds = entry.train_maps if which == "train" else entry.test_maps
            return [self._map(entry.spec, s) for s in seeds]
        if entry.id not in self.scenarios:
            self.scenarios[entry.id] = entry.scenario()
        return [self.scenarios[entry.id]]

    def _ck_path(self, tid):
        return self.out / "checkpoints" / f"{tid}.npz"

    def node(self, t):
        """The trained agent of ``t``: its checkpoint file, or a future."""
        if t.id in self.nodes:
            return self.nodes[t.id]
        path = self._ck_path(t.id)
        if path.is_file():
            ck = load_checkpoint(path)
            try:
                self.seconds[t.id] = json.loads(path.with_suffix(".json").read_text())["seconds"]
            except (OSError, ValueError, KeyError):
                self.seconds[t.id] = None
            self.nodes[t.id] = ck
            return ck
        shorter = [e for e in self.chains.get(t.key, ()) if e < t.episodes]
        prev, prev_id, done = None, None, 0
        if shorter:
            done = max(shorter)
            prev_t = replace(t, episodes=done)
            prev, prev_id = self.node(prev_t), prev_t.id
        fut = self.client.submit(
            train_run, self._scenarios(t.scenario, "train"), t.episodes - done, t.seed,
            t.decoder, self.sweep.configs[t.point], self.sweep.protocol, prev,
            self.sweep.agent, key=f"train-{t.id}")
        self.trainings[fut] = (t, prev_id)
        self.nodes[t.id] = fut
        return fut

    def trained(self, fut):
        t, prev_id = self.trainings[fut]
        try:
            ck, secs = fut.result()
        except Exception:  # noqa: BLE001 - its runs fail with it and say why
            return
        before = self.seconds.get(prev_id, 0.0) if prev_id else 0.0
        total = None if before is None else before + secs
        self.seconds[t.id] = total
        path = self._ck_path(t.id)
        save_checkpoint(path, ck)
        atomic_write_text(path.with_suffix(".json"), json.dumps({"seconds": total}) + "\n")

    def train_seconds(self, run):
        return None if run.training is None else self.seconds.get(run.training.id)

    def run(self, run, evaluate):
        sc = run.scenario
        starts = self.sweep.starts_of(sc)
        ck = None if run.training is None else self.node(run.training)
        spec = {"id": run.id, "policy": run.policy, "backend": run.backend, "seed": run.seed}
        return self.client.submit(evaluate, spec, ck, self._scenarios(sc, "test"),
                                  self.sweep.protocol, list(self.sweep.learning), starts,
                                  key=f"run-{self.sweep.digest}-{run.id}", retries=0)


def _write_run(out, sweep, run, res, train_s):
    d = Path(out) / run.id
    atomic_write_text(d / "records.csv", records_csv(res["records"]))
    info = {"params": run.params(sweep), "overrides": sweep.points[run.point],
            "training": None if run.training is None else run.training.id,
            "neurons": res["neurons"], "train_s": train_s, "eval_s": res["seconds"],
            "episodes_evaluated": len(res["records"])}
    (d / "failed.json").unlink(missing_ok=True)
    atomic_write_text(d / "run.json", json.dumps(info, indent=1, default=str) + "\n")


def _failed(out, run, exc):
    d = Path(out) / run.id
    atomic_write_text(d / "failed.json", json.dumps({
        "run_id": run.id, "error": f"{type(exc).__name__}: {exc}",
        "traceback": "".join(traceback.format_exception(exc))[-4000:]}, indent=1) + "\n")
