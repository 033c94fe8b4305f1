"""What ran on the paper's MicroBlaze: the decoder driver, critic, actor, templates, modules.

Public API
----------
Agent, Coprocessor, Decision        the MBA assembled from declarations (:mod:`.agent`)
Sensation, Moment                   what the firmware sees (:mod:`.template`)
Primitive, Composition              module declarations in Python (:mod:`.template`)
Declaration, load_declaration       agents declared in TOML files (:mod:`.declaration`)
MBA and the five declarations       Fig. 1, from ``agents/mba.toml`` (:mod:`.modules`)
AgentConfig, load_config, ...       the configuration (:mod:`.config`)
save_checkpoint, load_checkpoint, restore   checkpoints (:mod:`.checkpoint`)
ArmDecoderDriver                    register-level driver of one decoder (:mod:`.driver`)

This package imports nothing of :mod:`sim`, and of :mod:`hdl` only the contract
(:mod:`hdl.contract`: the register map and the parameters, as firmware includes a
register header), never the RTL or the golden model (import-linter contracts in
``pyproject.toml``): it knows the hardware only through the driver and the register
map.
"""

from .agent import Agent, Coprocessor, Decision
from .checkpoint import Checkpoint, load_checkpoint, restore, save_checkpoint
from .config import AgentConfig, Learner, Senses, default_config, load_config, parse_config
from .declaration import Declaration, load_declaration, parse_declaration, paper_declaration
from .driver import ArmDecoderDriver
from .modules import (CRUISE, GOAL_SEEKING, MBA, OBSTACLE_AVOIDING, SAFETY_ENSURANCE,
                      VACANCY_PURSUING)
from .template import Composition, Moment, ModuleStep, Primitive, Sensation, mix_pair

__all__ = [
    "Agent", "Coprocessor", "Decision", "Sensation", "Moment", "ModuleStep", "Primitive",
    "Composition", "mix_pair", "MBA", "GOAL_SEEKING", "OBSTACLE_AVOIDING", "VACANCY_PURSUING",
    "CRUISE", "SAFETY_ENSURANCE", "AgentConfig", "Senses", "Learner", "default_config",
    "load_config", "parse_config", "Checkpoint", "save_checkpoint", "load_checkpoint",
    "restore", "ArmDecoderDriver", "Declaration", "load_declaration", "parse_declaration",
    "paper_declaration",
]
