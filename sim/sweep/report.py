"""A sweep's tables and plots, made from its run directories (:func:`write_report`).

``runs.csv`` / ``runs.json``     one row per run and learning mode: the run's
                                 parameters (the swept keys by name), its success,
                                 bumps, bump loops, steps, the trained agent's neurons
                                 per module, training and evaluation seconds; a failed
                                 run's row says ``failed`` and why
``points.csv`` / ``points.json`` one row per grid point (scenario, policy, backend,
                                 point, learning mode) over its seeds and starts:
                                 :func:`sim.evaluate.aggregate` (success with its 95%
                                 Wilson interval, bumps, steps, loop-free runs) plus
                                 neurons per module and training seconds (means over
                                 the seeds)
``episodes.csv``                 every protocol record, with its run's parameters
``plots/success-vs-KEY.png``     success against each swept key (Wilson intervals)
``plots/heatmap-K1-K2-P.png``    success over each pair of swept keys, per policy
``plots/success.png``            (nothing swept) success per scenario and policy

pyarrow is not a dependency, so the tables are CSV and JSON (``docs/sweeps.md``).
"""

from __future__ import annotations

import csv
import io
import json
import statistics
from pathlib import Path

from hdl.contract.fileio import atomic_write_bytes, atomic_write_text
from ..evaluate import aggregate

__all__ = ["write_report", "read_runs", "run_rows", "point_rows", "plots", "run_done"]


def _bool(text):
    return text == "True"


def _read_records(path):
    out = []
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            r = dict(r)
            for k in ("seed", "start", "steps", "bumps", "bump_loops", "neurons"):
                r[k] = int(r[k])
            for k in ("path_length_cm", "min_clearance_cm", "final_goal_distance_cm"):
                r[k] = float(r[k])
            r["learning"], r["reached"] = _bool(r["learning"]), _bool(r["reached"])
            out.append(r)
    return out


def run_done(out, run_id):
    """Whether run ``run_id``'s outputs in ``out`` are complete."""
    d = Path(out) / run_id
    return (d / "run.json").is_file() and (d / "records.csv").is_file()


def read_runs(out, sweep):
    """``(run, info, records or None, error or None)`` for every run of ``sweep`` that
    has outputs in ``out``."""
    rows = []
    for run in sweep.runs():
        d = Path(out) / run.id
        if run_done(out, run.id):
            rows.append((run, json.loads((d / "run.json").read_text()),
                         _read_records(d / "records.csv"), None))
        elif (d / "failed.json").is_file():
            rows.append((run, None, None, json.loads((d / "failed.json").read_text())["error"]))
    return rows


def _csv(rows, fields):
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=fields, lineterminator="\n", extrasaction="ignore")
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


def _fields(rows):
    fields = []
    for r in rows:
        fields += [k for k in r if k not in fields]
    return fields


def _modules(rows):
    names = []
    for _, info, _, _ in rows:
        if info:
            names += [n for n in info["neurons"] if n not in names]
    return names


def run_rows(rows, sweep):
    """The rows of ``runs.csv``."""
    modules = _modules(rows)
    out = []
    for run, info, recs, err in rows:
        base = run.params(sweep)
        if err is not None:
            out.append({**base, "status": "failed", "error": err})
            continue
        for learn in sweep.learning:
            sel = [r for r in recs if r["learning"] == learn]
            if not sel:
                continue
            a = aggregate(sel)
            out.append({**base, "learning": learn, "status": "done", "evaluated": a["runs"],
                        "reached": a["reached"], "success": round(a["success"], 4),
                        "bumps": round(a["bumps"], 3), "bump_loops": a["bump_loops"],
                        "loop_free": round(a["loop_free"], 4), "steps": round(a["steps"], 1),
                        **{f"neurons_{m}": info["neurons"].get(m, "") for m in modules},
                        "train_s": _round(info["train_s"]), "eval_s": _round(info["eval_s"])})
    return out


def _round(v, nd=2):
    return "" if v is None else round(v, nd)


def _group_key(run, learn):
    return (run.scenario.id, run.policy, run.backend, run.point, learn)


def point_rows(rows, sweep):
    """The rows of ``points.csv``: one per (scenario, policy, backend, point, learning)."""
    modules = _modules(rows)
    groups = {}
    for run, info, recs, err in rows:
        if err is not None:
            continue
        for learn in sweep.learning:
            sel = [r for r in recs if r["learning"] == learn]
            if sel:
                g = groups.setdefault(_group_key(run, learn), {"run": run, "recs": [],
                                                               "infos": []})
                g["recs"] += sel
                g["infos"].append(info)
    out = []
    for (sc, policy, backend, point, learn), g in groups.items():
        run = g["run"]
        p = run.params(sweep)
        a = aggregate(g["recs"])
        lo, hi = a["ci95"]
        train = [i["train_s"] for i in g["infos"] if i["train_s"] is not None]
        row = {"scenario": sc, "policy": policy, "backend": backend, "point": point,
               "episodes": p["episodes"],
               **{k: v for k, v in p.items() if k in sweep.swept and k != "episodes"},
               "learning": learn, "seeds": len(g["infos"]), "runs": a["runs"],
               "reached": a["reached"], "success": round(a["success"], 4),
               "ci95_low": round(lo, 4), "ci95_high": round(hi, 4),
               "bumps": round(a["bumps"], 3), "steps": round(a["steps"], 1),
               "steps_reached": _round(a["steps_reached"], 1),
               "bump_loops": a["bump_loops"], "loop_free": round(a["loop_free"], 4),
               "path_length_cm": round(a["path_length_cm"], 1),
               "min_clearance_cm": round(a["min_clearance_cm"], 1),
               "neurons": round(a["neurons"], 1)}
        for m in modules:
            vals = [i["neurons"][m] for i in g["infos"] if m in i["neurons"]]
            row[f"neurons_{m}"] = round(statistics.mean(vals), 1) if vals else ""
        row["train_s"] = round(statistics.mean(train), 2) if train else ""
        out.append(row)
    return out


def episode_rows(rows, sweep):
    out = []
    for run, _info, recs, err in rows:
        if err is not None:
            continue
        p = run.params(sweep)
        # the record's scenario is the map's own name (a family's map, a file's name)
        out += [{**p, "map": r["scenario"], **{k: v for k, v in r.items()
                                               if k not in p and k != "scenario"}}
                for r in recs]
    return out


def write_report(out, sweep):
    """Write the tables and plots of the runs complete (or failed) in ``out``."""
    out = Path(out)
    rows = read_runs(out, sweep)
    runs = run_rows(rows, sweep)
    points = point_rows(rows, sweep)
    episodes = episode_rows(rows, sweep)
    for name, table in (("runs", runs), ("points", points)):
        atomic_write_text(out / f"{name}.csv", _csv(table, _fields(table)))
        atomic_write_text(out / f"{name}.json", json.dumps(table, indent=1, default=str) + "\n")
    atomic_write_text(out / "episodes.csv", _csv(episodes, _fields(episodes)))
    atomic_write_text(out / "table.md", markdown(points, sweep))
    if points:
        for name, png in plots(points, sweep).items():
            atomic_write_bytes(out / "plots" / name, png)
    return {"runs": runs, "points": points}


# ---------------------------------------------------------------------------- markdown
HEAD = ("| policy | reached | success (95% CI) | bumps/run | bump loops (runs without) | "
        "steps (reached) | path cm | clearance cm | neurons | train s/seed |")
RULE = "|---|---|---|---|---|---|---|---|---|---|"


def _row_name(r, sweep):
    name = r["policy"]
    if len(sweep.backends) > 1:
        name += f" ({r['backend']})"
    for key in sweep.swept:
        name += f", {key} = {_label(r['episodes'] if key == 'episodes' else r.get(key))}"
    return name


def _row_md(r, sweep):
    steps = "-" if r["steps_reached"] == "" else f"{r['steps_reached']:.0f}"
    return (f"| {_row_name(r, sweep)} | {r['reached']}/{r['runs']} | {100 * r['success']:.0f}% "
            f"({100 * r['ci95_low']:.0f}-{100 * r['ci95_high']:.0f}) | {r['bumps']:.2f} | "
            f"{r['bump_loops']} ({100 * r['loop_free']:.0f}%) | {steps} | "
            f"{r['path_length_cm']:.0f} | {r['min_clearance_cm']:.0f} | {r['neurons']:.0f} | "
            f"{'-' if r['train_s'] == '' else format(r['train_s'], '.1f')} |")


def markdown(points, sweep):
    """``table.md``: a summary (success / bumps per run / runs without a bump loop, one
    row per scenario and learning mode, one column per policy, when nothing is swept),
    then one full table per scenario and learning mode."""
    out = [f"Sweep `{sweep.name}` ({sweep.digest}): {sweep.description}", "",
           f"Protocol: {len(sweep.seeds)} training seeds, {sweep.starts} starts, start jitter "
           f"{sweep.protocol.start_jitter[0]:g} cm / {sweep.protocol.start_jitter[1]:g} deg, "
           f"noise {sweep.protocol.noise_sigma:g} cm, dropout {sweep.protocol.dropout:g}.", ""]
    scen = list(dict.fromkeys(r["scenario"] for r in points))
    if not sweep.swept and points:
        cols = list(dict.fromkeys((r["policy"], r["backend"]) for r in points))
        out += ["Success (reached of runs) / bumps per run / runs without a bump loop:", "",
                "| scenario | " + " | ".join(p if len(sweep.backends) == 1 else f"{p} ({b})"
                                             for p, b in cols) + " |",
                "|---|" + "---|" * len(cols)]
        for sc in scen:
            for learn in sweep.learning:
                cells = []
                for pol, be in cols:
                    r = next((r for r in points if (r["scenario"], r["policy"], r["backend"],
                                                    r["learning"]) == (sc, pol, be, learn)), None)
                    cells.append("-" if r is None else
                                 f"{r['reached']}/{r['runs']} / {r['bumps']:.2f} / "
                                 f"{100 * r['loop_free']:.0f}%")
                out.append(f"| {sc}, learning {'on' if learn else 'off'} | "
                           + " | ".join(cells) + " |")
        out.append("")
    for sc in scen:
        for learn in sweep.learning:
            sel = [r for r in points if r["scenario"] == sc and r["learning"] == learn]
            if not sel:
                continue
            eps = sorted({r["episodes"] for r in sel if r["policy"] not in ("untrained",
                                                                             "reference")})
            trained = f", trained {', '.join(map(str, eps))} episodes" if eps else ""
            out += [f"**{sc}{trained}, learning {'on' if learn else 'off'}**", "", HEAD, RULE]
            out += [_row_md(r, sweep) for r in sel]
            out.append("")
    return "\n".join(out) + "\n"


# ---------------------------------------------------------------------------- plots
def _label(v):
    return json.dumps(v) if isinstance(v, (list, dict)) else str(v)


def _series(points):
    """Rows grouped by what a plot's line is: scenario, policy, backend, learning."""
    series = {}
    for r in points:
        series.setdefault((r["scenario"], r["policy"], r["backend"], r["learning"]),
                          []).append(r)
    return series


def _pool(rows):
    """Success over rows that a plot puts in one place (their runs added up)."""
    from ..evaluate import wilson_interval
    n = sum(r["runs"] for r in rows)
    k = sum(r["reached"] for r in rows)
    lo, hi = wilson_interval(k, n)
    return k / n, lo, hi


def plots(points, sweep):
    """``{file name: PNG bytes}`` (module docstring)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..world.plot import figure_bytes

    out = {}
    keys = list(sweep.swept)
    if not keys:
        scen = list(dict.fromkeys(r["scenario"] for r in points))
        combos = list(dict.fromkeys((r["policy"], r["backend"]) for r in points))
        fig, axes = plt.subplots(1, len(sweep.learning), figsize=(7 * len(sweep.learning), 4.5),
                                 squeeze=False)
        width = 0.8 / max(1, len(combos))
        for ax, learn in zip(axes[0], sweep.learning):
            for c, (pol, be) in enumerate(combos):
                xs, ys, err = [], [], [[], []]
                for i, sc in enumerate(scen):
                    sel = [r for r in points if r["scenario"] == sc and r["policy"] == pol
                           and r["backend"] == be and r["learning"] == learn]
                    if sel:
                        s, lo, hi = _pool(sel)
                        xs.append(i + (c - (len(combos) - 1) / 2) * width)
                        ys.append(s)
                        err[0].append(s - lo)
                        err[1].append(hi - s)
                ax.bar(xs, ys, width, yerr=err, capsize=2,
                       label=pol if len(sweep.backends) == 1 else f"{pol} ({be})")
            ax.set_xticks(range(len(scen)), scen, rotation=15)
            ax.set_ylim(0, 1.05)
            ax.set_ylabel("success")
            ax.set_title(f"learning {'on' if learn else 'off'}")
        axes[0][0].legend(fontsize=8)
        fig.suptitle(f"{sweep.name}: success with 95% Wilson intervals")
        fig.tight_layout()
        out["success.png"] = figure_bytes(fig, "png")
        plt.close(fig)
        return out
    scen = list(dict.fromkeys(r["scenario"] for r in points))
    for key in keys:
        fig, axes = plt.subplots(2, len(scen), figsize=(4.5 * len(scen) + 1, 7), squeeze=False,
                                 sharex=True)
        for (sc, pol, be, learn), rows in _series(points).items():
            by = {}
            for r in rows:
                by.setdefault(_value(r, key), []).append(r)
            if pol == "reference" or set(by) == {""}:   # no parameter: a level line
                col = scen.index(sc)
                axes[0][col].axhline(_pool(rows)[0], ls="--", color="grey", lw=1,
                                     label=f"{pol} (any {key})")
                axes[1][col].axhline(sum(r["bumps"] * r["runs"] for r in rows)
                                     / sum(r["runs"] for r in rows), ls="--", color="grey", lw=1)
                continue
            xs = _sorted(by)
            numeric = all(_is_number(x) for x in xs)
            xv = [float(x) for x in xs] if numeric else xs
            vals = [_pool(by[x]) for x in xs]
            bumps = [sum(r["bumps"] * r["runs"] for r in by[x]) / sum(r["runs"] for r in by[x])
                     for x in xs]
            on_be = "" if len(sweep.backends) == 1 else f" ({be})"
            on_learn = "" if len(sweep.learning) == 1 else \
                ", learning " + ("on" if learn else "off")
            label = f"{pol}{on_be}{on_learn}"
            col = scen.index(sc)
            axes[0][col].errorbar(xv, [v[0] for v in vals],
                                  yerr=[[v[0] - v[1] for v in vals], [v[2] - v[0] for v in vals]],
                                  marker="o", capsize=3, label=label)
            axes[1][col].plot(xv, bumps, marker="o", label=label)
        for col, sc in enumerate(scen):
            axes[0][col].set_title(sc)
            axes[0][col].set_ylim(-0.05, 1.05)
            axes[1][col].set_xlabel(key)
        axes[0][0].set_ylabel("success (95% Wilson interval)")
        axes[1][0].set_ylabel("bumps per run")
        axes[0][0].legend(fontsize=7)
        learn_txt = "" if len(sweep.learning) > 1 else \
            f", learning {'on' if sweep.learning[0] else 'off'}"
        fig.suptitle(f"{sweep.name}: success and bumps against {key} ({len(sweep.seeds)} seeds"
                     f"{learn_txt})")
        fig.tight_layout()
        out[f"success-vs-{_file(key)}.png"] = figure_bytes(fig, "png")
        plt.close(fig)
    for i, k1 in enumerate(keys):
        for k2 in keys[i + 1:]:
            for pol in dict.fromkeys(r["policy"] for r in points):
                sel = [r for r in points if r["policy"] == pol]
                if pol == "reference" or all(_value(r, k1) == "" or _value(r, k2) == ""
                                             for r in sel):
                    continue                        # the two keys do not matter to it
                out[f"heatmap-{_file(k1)}-{_file(k2)}-{_file(pol)}.png"] = _heatmap(
                    [r for r in points if r["policy"] == pol], k1, k2, pol, sweep, plt)
    return out


def _value(r, key):
    return _label(r["episodes"] if key == "episodes" else r.get(key))


def _heatmap(points, k1, k2, pol, sweep, plt):
    from ..world.plot import figure_bytes
    scen = list(dict.fromkeys(r["scenario"] for r in points))
    modes = list(sweep.learning)
    fig, axes = plt.subplots(len(scen), len(modes), figsize=(4.5 * len(modes), 3.6 * len(scen)),
                             squeeze=False, layout="constrained")
    for a, sc in enumerate(scen):
        for b, learn in enumerate(modes):
            sel = [r for r in points if r["scenario"] == sc and r["learning"] == learn]
            xs = _sorted(dict.fromkeys(_value(r, k1) for r in sel))
            ys = _sorted(dict.fromkeys(_value(r, k2) for r in sel))
            grid = [[float("nan")] * len(xs) for _ in ys]
            for yi, y in enumerate(ys):
                for xi, x in enumerate(xs):
                    cell = [r for r in sel if _value(r, k1) == x and _value(r, k2) == y]
                    if cell:
                        grid[yi][xi] = _pool(cell)[0]
            ax = axes[a][b]
            im = ax.imshow(grid, origin="lower", vmin=0, vmax=1, cmap="viridis", aspect="auto")
            for yi in range(len(ys)):
                for xi in range(len(xs)):
                    if grid[yi][xi] == grid[yi][xi]:
                        ax.text(xi, yi, f"{grid[yi][xi]:.2f}", ha="center", va="center",
                                color="w" if grid[yi][xi] < 0.6 else "k", fontsize=8)
            ax.set_xticks(range(len(xs)), xs)
            ax.set_yticks(range(len(ys)), ys)
            ax.set_xlabel(k1)
            ax.set_ylabel(k2)
            ax.set_title(f"{sc}, learning {'on' if learn else 'off'}", fontsize=9)
    fig.colorbar(im, ax=axes.ravel().tolist(), label="success")
    fig.suptitle(f"{sweep.name}: success of {pol}")
    png = figure_bytes(fig, "png")
    plt.close(fig)
    return png


def _is_number(text):
    try:
        float(text)
        return True
    except ValueError:
        return False


def _sorted(values):
    values = list(values)
    return sorted(values, key=float) if all(_is_number(v) for v in values) else values


def _file(text):
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in str(text))
