"""Verilog generation of the ARM decoder."""

from amaranth.back import verilog

from ..fileio import atomic_write_text
from .decoder import ArmDecoder

__all__ = ["decoder_verilog", "write_verilog"]


def decoder_verilog(params, learning=None, *, name="arm_decoder"):
    """Plain Verilog-2005 of one :class:`ArmDecoder` with top module ``name``.

    Ports: ``clk``, ``rst`` (active high), ``s_axil__*`` (AXI4-Lite), ``irq``, ``busy``.
    """
    return verilog.convert(ArmDecoder(params, learning=learning), name=name, emit_src=False)


def write_verilog(path, params, learning=None, *, name="arm_decoder"):
    atomic_write_text(path, decoder_verilog(params, learning, name=name))
