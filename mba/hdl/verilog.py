"""Verilog generation of the ARM decoder and of the coprocessor."""

import re

from amaranth.back import verilog

from ..fileio import atomic_write_text
from .coprocessor import Coprocessor
from .decoder import ArmDecoder

__all__ = ["decoder_verilog", "write_verilog", "coprocessor_verilog", "write_coprocessor_verilog",
           "merge_clocked_assignments"]

# One flip-flop as Amaranth's Verilog backend writes it: a process of one non-blocking
# assignment.
_FF = re.compile(r"^  always @\(posedge (\w+)\)\n(    [^\n;]+ <= [^\n;]+;\n)", re.M)


def merge_clocked_assignments(text):
    """The same design with each module's one-assignment clocked processes merged into
    one process per clock (at the end of the module).

    Amaranth writes every flip-flop as its own ``always @(posedge clk) q <= d;``.
    An event-driven simulator wakes each of those processes on every clock edge; Icarus
    spends most of an idle cycle there (measured: a five-decoder coprocessor clocks 1.7
    times faster merged). Non-blocking assignments to distinct registers in one process
    are the same circuit as in many, so nothing else changes; processes with more than
    one statement (memory ports) are left alone.
    """
    out = []
    for chunk in re.split(r"(?m)^(?=module )", text):
        ffs = {}
        def take(m):
            ffs.setdefault(m.group(1), []).append(m.group(2))
            return ""
        body = _FF.sub(take, chunk)
        if ffs:
            end = body.rindex("endmodule")
            merged = "".join(
                f"  always @(posedge {clk}) begin\n"
                + "".join(regs) + "  end\n"
                for clk, regs in ffs.items())
            body = body[:end] + merged + body[end:]
        out.append(body)
    return "".join(out)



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
