"""Verilog generation of the ARM decoder and of the coprocessor."""

from amaranth.back import verilog

from ..fileio import atomic_write_text
from .coprocessor import Coprocessor
from .decoder import ArmDecoder

__all__ = ["decoder_verilog", "write_verilog", "coprocessor_verilog", "write_coprocessor_verilog"]


def decoder_verilog(params, learning=None, *, name="arm_decoder"):
    """Plain Verilog-2005 of one :class:`ArmDecoder` with top module ``name``.

    Ports: ``clk``, ``rst`` (active high), ``s_axil__*`` (AXI4-Lite), ``irq``, ``busy``.
    """
    return verilog.convert(ArmDecoder(params, learning=learning), name=name, emit_src=False)


def write_verilog(path, params, learning=None, *, name="arm_decoder"):
    atomic_write_text(path, decoder_verilog(params, learning, name=name))


def coprocessor_verilog(decoders=None, learning=None, *, name="mba_coprocessor"):
    """Plain Verilog-2005 of a :class:`~.coprocessor.Coprocessor` of ``decoders``
    (a sequence of DecoderParams; five default decoders when None).

    Ports: ``clk``, ``rst``, ``s_axil__*`` (AXI4-Lite, 16-bit address), ``irq``,
    ``irqs`` (one bit per decoder), ``busy``.
    """
    return verilog.convert(Coprocessor(decoders=decoders, learning=learning), name=name,
                           emit_src=False)


def write_coprocessor_verilog(path, decoders=None, learning=None, *, name="mba_coprocessor"):
    atomic_write_text(path, coprocessor_verilog(decoders, learning, name=name))
