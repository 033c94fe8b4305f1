"""Command-line options for a decoder's shape and learning constants, shared by every
subcommand that builds or runs a decoder."""

from .params import DecoderParams, LearningParams

__all__ = ["add_decoder_options", "add_learning_options", "params_from_args",
           "learning_from_args"]

_SHAPE = (("--neurons", "neurons", 128, "N, neurons in the memory"),
          ("--dims", "dims", 2, "n, input dimensions"),
          ("--width", "width", 8, "W, bits of a normalised input"),
          ("--lanes", "lanes", 1, "L, neurons compared per cycle"),
          ("--centre-frac", "centre_frac", 8, "F_C, centre fraction bits below the input LSB"))


def add_decoder_options(parser, **defaults):
    g = parser.add_argument_group("decoder shape")
    for flag, dest, default, help_ in _SHAPE:
        d = defaults.get(dest, default)
        g.add_argument(flag, dest=dest, type=int, default=d, metavar="INT",
                       help=f"{help_} (default {d})")


def add_learning_options(parser):
    g = parser.add_argument_group("learning constants (reset values of the registers)")
    lp = LearningParams()
    for name, kind, help_ in (
            ("t_ini", float, "threshold of a new neuron, normalised units"),
            ("t_min", float, "threshold floor of eqs. (2), (3)"),
            ("pr_min", float, "Pr floor of step 5"),
            ("alpha", float, "centre rate of eq. (1), rounded to a power of two"),
            ("gamma", float, "threshold decay of eqs. (2), (3), rounded to a power of two"),
            ("eta", float, "Pr decay of step 5, rounded to a power of two"),
            ("prune_at", int, "prune only with at least this many neurons in use"),
            ("seed", int, "LFSR seed")):
        default = getattr(lp, name)
        g.add_argument("--" + name.replace("_", "-"), dest=name, type=kind, default=default,
                       metavar="X", help=f"{help_} (default {default:g})")


def params_from_args(args):
    return DecoderParams(**{dest: getattr(args, dest) for _, dest, _, _ in _SHAPE})


def learning_from_args(args):
    names = ("t_ini", "t_min", "pr_min", "alpha", "gamma", "eta", "prune_at", "seed")
    return LearningParams(**{n: getattr(args, n) for n in names})
