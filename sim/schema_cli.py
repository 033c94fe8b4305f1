"""``mba schema FORMAT``: the JSON Schema of each file a user writes, from the models
that read it (:mod:`hdl.contract.validation`), for editors and ``taplo``.

``docs/schemas/FORMAT.schema.json`` are these schemas as printed (``mba schema FORMAT >
docs/schemas/FORMAT.schema.json``; a test holds them equal); ``docs/schemas.md`` says
how to use them.
"""

from __future__ import annotations

import json

from firmware.config import ConfigFile
from firmware.declaration import AgentFile
from hdl.contract.validation import json_schema
from .sweep.spec import SweepFile
from .world.scenario import ScenarioFile

__all__ = ["FORMATS", "schema_text", "register"]

#: Format -> (model, title, description).
FORMATS = {
    "config": (ConfigFile, "mba agent configuration",
               "Every learning parameter of the firmware (configs/default.toml, "
               "docs/firmware.md)."),
    "agent": (AgentFile, "mba agent declaration",
              "A whole MBA as data: its modules, their inputs, rules and rewards "
              "(firmware/agents/mba.toml, docs/agents.md)."),
    "scenario": (ScenarioFile, "mba scenario",
                 "A world, a start pose, a goal and a task, in cm and degrees "
                 "(sim/world/scenarios/, docs/world.md)."),
    "sweep": (SweepFile, "mba sweep",
              "What mba sweep runs: seeds, policies, scenarios, a grid of configuration "
              "points (sweeps/, docs/sweeps.md)."),
}


def schema_text(name):
    """The JSON Schema of format ``name`` as the text ``mba schema`` prints."""
    return json.dumps(json_schema(*FORMATS[name]), indent=2) + "\n"


def register(subparsers):
    """Add ``schema`` to the ``mba`` command."""
    p = subparsers.add_parser(
        "schema", help="print the JSON Schema of a file format (for editors and taplo)",
        description="Print the JSON Schema of a file format: config (agent configuration), "
                    "agent (agent declaration), scenario, sweep (docs/schemas.md).")
    p.add_argument("format", choices=tuple(FORMATS))
    p.set_defaults(func=lambda args: print(schema_text(args.format), end="") or 0)
