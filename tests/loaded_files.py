"""What every shipped file loads to, as JSON-ready data (``test_schemas.py`` compares it
with ``tests/data/loaded_before.json``, written by the loaders before pydantic read the
files: ``python tests/loaded_files.py > tests/data/loaded_before.json``)."""

import dataclasses
import glob
import json
import sys


def _plain(value):
    return json.loads(json.dumps(value, default=repr))


def snapshot():
    """Each shipped file -> what its loader gives (every field that compares)."""
    from firmware.config import AgentConfig, load_config
    from firmware.declaration import load_declaration
    from sim.sweep import load_sweep
    from sim.world.scenario import builtin_names, load_scenario

    out = {}
    for name in builtin_names():
        sc = load_scenario(name)
        out[f"scenario:{name}"] = _plain({f.name: getattr(sc, f.name) for f in
                                          dataclasses.fields(sc) if f.compare})
    cfg = load_config("configs/default.toml")
    decl = load_declaration("mba")
    out["configs/default.toml"] = _plain({
        "dict": cfg.to_dict(), "equal_to_defaults": [cfg.seed == AgentConfig().seed,
                                                     cfg.senses == AgentConfig().senses],
        "modules": [repr(m) for m in cfg.module_configs(decl.modules, decl.name)]})
    for path in ["firmware/agents/mba.toml", *sorted(glob.glob("examples/*.toml"))]:
        if "[[module]]" in open(path).read():
            d = load_declaration(path)
            out[path] = _plain({"dict": d.to_dict(), "digest": d.digest, "name": d.name,
                                "root": d.root, "modules": [repr(m.ranges) + m.name + m.judges
                                                            for m in d.modules]})
    for path in sorted(glob.glob("sweeps/*.toml") + glob.glob("examples/*.toml")):
        if "[sweep]" in open(path).read():
            s = load_sweep(path)
            out[path] = _plain({"digest": s.digest, "plan": s.plan(), "seeds": s.seeds,
                                "protocol": repr(s.protocol), "points": s.points,
                                "swept": s.swept, "configs": [c.to_dict() for c in s.configs],
                                "runs": [r.id for r in s.runs()][:200],
                                "scenarios": [repr(e) for e in s.scenarios],
                                "agent": s.agent.digest})
    return out


if __name__ == "__main__":
    json.dump(snapshot(), sys.stdout, indent=1, sort_keys=True)
    print()
