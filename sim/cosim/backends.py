"""Decoder backends by name: each is a register bus that the firmware's driver uses.

``model``      the bit-exact golden model (:mod:`hdl.contract.model`)
``amaranth``   the RTL in Amaranth's simulator (:mod:`sim.cosim.amaranth_backend`)
``icarus``     the generated Verilog under cocotb and Icarus (:mod:`sim.cosim`)
``verilator``  the generated Verilog under cocotb and Verilator
``serial``     a board on a serial port: its coprocessor behind the UART bridge
               (:mod:`hdl.contract.bridge`); ``mba run`` only (:mod:`sim.run`)

The cocotb backends run inside the simulator's process: the firmware goes there
(:mod:`sim.cosim.closed_loop`, :mod:`sim.cosim.decode_job`), so :func:`open_bus` offers
only the in-process ones. :func:`make_agent` is the firmware's agent with fresh decoders
on one of them; :class:`CountingBus` counts the accesses of ``mba run``'s figures.

Decoder variants (``decoder=``) of the model backend: ``"arm"`` (the ARM decoder, the
default and the only one the RTL has) and ``"grid:G"``, the fixed partition of
:class:`~hdl.contract.grid.FixedGridDecoder` with G regions per input (a baseline).
"""

import re

from firmware.agent import Agent
from firmware.config import AgentConfig
from firmware.declaration import (Declaration, check_declarations, declared_modules,
                                  paper_declaration)
from firmware.driver import run_ops
from hdl.contract.errors import MbaError
from ..loop import agent_shapes

__all__ = ["BACKENDS", "RUN_BACKENDS", "IN_PROCESS_BACKENDS", "open_bus", "open_buses",
           "make_agent", "CountingBus", "parse_decoder", "grid_config"]

BACKENDS = ("model", "amaranth", "icarus", "verilator")
#: Backends of ``mba run``: the decoder backends and a board on a serial port.
RUN_BACKENDS = BACKENDS + ("serial",)
#: Backends :func:`open_buses` can open in this process.
IN_PROCESS_BACKENDS = ("model", "amaranth")


#: G of a fixed grid's ``grid:G``: one spelling each (no leading zeros), up to 6 digits.
GRID_CELLS_PATTERN = r"[1-9][0-9]{0,5}"


def parse_decoder(spec):
    """``"arm"`` -> None; ``"grid:G"`` -> G (regions per input). Anything else: one error."""
    if spec in (None, "arm"):
        return None
    head, _, tail = str(spec).partition(":")
    if head == "grid" and re.fullmatch(GRID_CELLS_PATTERN, tail):
        return int(tail)
    raise MbaError(f"decoder {spec!r} is not allowed; allowed: arm, grid:G (G regions per "
                   "input, an integer >= 1 written without leading zeros)")


def grid_config(config, cells, modules=None):
    """``config`` with every module's decoder just large enough for a grid of ``cells``
    regions per input (the neurons a fixed grid needs; the weights follow)."""
    from hdl.contract.grid import grid_cells
    for d in declared_modules(modules):
        config = config.with_module(d.name, neurons=max(2, grid_cells(cells, d.dims)))
    return config


def open_bus(name, params, *, learning=None, waves=None, decoder=None):
    """A fresh decoder of shape ``params`` on backend ``name``, as a register bus."""
    cells = parse_decoder(decoder)
    if cells is not None:
        if name != "model":
            raise MbaError(f"decoder {decoder!r} exists on the model backend only, not on "
                           f"{name!r}")
        from hdl.contract.grid import FixedGridDecoder
        return FixedGridDecoder(params, cells=cells, learning=learning)
    if name == "model":
        from hdl.contract.model import ArmDecoderModel
        return ArmDecoderModel(params, learning=learning)
    if name == "amaranth":
        from sim.cosim.amaranth_backend import AmaranthBus
        return AmaranthBus(params, learning=learning, vcd=waves)
    if name in ("icarus", "verilator"):
        raise MbaError(f"backend {name!r} runs inside a cocotb simulation, not in this process")
    raise MbaError(f"unknown backend {name!r}: choose one of {', '.join(BACKENDS)}")


def open_buses(backend, shapes, *, waves=None, decoder=None):
    """One fresh decoder per shape on an in-process backend (``model`` or ``amaranth``)."""
    if backend not in IN_PROCESS_BACKENDS:
        raise MbaError(f"backend {backend!r} cannot run the closed loop in this process; "
                       f"allowed: {', '.join(IN_PROCESS_BACKENDS)}")
    buses = []
    for k, shape in enumerate(shapes):
        vcd = None if waves is None else f"{waves}.{k}.vcd"
        buses.append(open_bus(backend, shape, waves=vcd, decoder=decoder))
    return buses


def make_agent(backend="model", config=None, modules=None, *, waves=None, decoder=None):
    """An :class:`~firmware.agent.Agent` with fresh decoders on ``backend``.

    ``modules``: a :class:`~firmware.declaration.Declaration` or Python declarations
    (default the paper's). ``decoder="grid:G"`` (model backend): fixed-grid decoders,
    each module's sized by :func:`grid_config`."""
    config = config if config is not None else AgentConfig()
    modules = paper_declaration() if modules is None else modules
    if not isinstance(modules, Declaration):
        modules = tuple(modules)
        check_declarations(modules)
    cells = parse_decoder(decoder)
    if cells is not None:
        config = grid_config(config, cells, modules)
    return Agent(open_buses(backend, agent_shapes(config, modules), waves=waves,
                            decoder=decoder), config, modules)


class CountingBus:
    """Counts the register accesses that pass through to ``bus``."""

    def __init__(self, bus):
        self.bus = bus
        self.accesses = 0

    def read(self, addr):
        self.accesses += 1
        return self.bus.read(addr)

    def write(self, addr, data, strb=0xF):
        self.accesses += 1
        return self.bus.write(addr, data, strb)

    def wait_idle(self):
        self.bus.wait_idle()

    def batch(self, ops):
        self.accesses += sum(op[0] != "wait" for op in ops)
        return run_ops(self.bus, ops)

    def flush(self):
        """Send the writes a bus holds back (:meth:`SerialBus.flush
        <hdl.contract.bridge.SerialBus.flush>`); nothing on others."""
        flush = getattr(self.bus, "flush", None)
        if flush is not None:
            flush()
