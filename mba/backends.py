"""Decoder backends by name: each is a register bus that the firmware's driver uses.

``model``      the bit-exact golden model (:mod:`mba.decoder.model`)
``amaranth``   the RTL in Amaranth's simulator (:mod:`mba.hdl.sim_backend`)
``icarus``     the generated Verilog under cocotb and Icarus (:mod:`mba.rtlsim`)
``verilator``  the generated Verilog under cocotb and Verilator

The cocotb backends run inside the simulator's process: the firmware goes there
(``mba.rtlsim``), so :func:`open_bus` offers only the in-process ones.
"""

from .errors import MbaError

BACKENDS = ("model", "amaranth", "icarus", "verilator")


def open_bus(name, params, *, learning=None, waves=None):
    """A fresh decoder of shape ``params`` on backend ``name``, as a register bus."""
    if name == "model":
        from .decoder.model import ArmDecoderModel
        return ArmDecoderModel(params, learning=learning)
    if name == "amaranth":
        from .hdl.sim_backend import AmaranthBus
        return AmaranthBus(params, learning=learning, vcd=waves)
    if name in ("icarus", "verilator"):
        raise MbaError(f"backend {name!r} runs inside a cocotb simulation, not in this process")
    raise MbaError(f"unknown backend {name!r}: choose one of {', '.join(BACKENDS)}")
