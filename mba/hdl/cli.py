"""``mba verilog``: Verilog of the ARM decoder."""

from ..decoder.options import (add_decoder_options, add_learning_options,
                               learning_from_args, params_from_args)


def register(sub):
    p = sub.add_parser("verilog", help="write the ARM decoder as Verilog",
                       description="Write one ARM decoder (AXI4-Lite slave) as plain Verilog "
                                   "for Icarus, Verilator and yosys/ISE.")
    add_decoder_options(p)
    add_learning_options(p)
    p.add_argument("--name", default="arm_decoder", help="top module name (default arm_decoder)")
    p.add_argument("-o", "--out", required=True, metavar="FILE.v", help="output file")
    p.set_defaults(func=_verilog)


def _verilog(args):
    from .verilog import write_verilog
    params = params_from_args(args)
    learning = learning_from_args(args)
    write_verilog(args.out, params, learning, name=args.name)
    print(f"wrote {args.out}: arm_decoder N={params.neurons} n={params.dims} "
          f"W={params.width} L={params.lanes} F_C={params.centre_frac}")
    return 0
