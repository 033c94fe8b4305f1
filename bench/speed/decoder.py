"""ARM decoder benchmark: decode latency in cycles (measured on the RTL in Amaranth's
simulator, beside the spec's formula) for N x L, and the golden model's online
decodes per second. Prints its figures; docs/arm-decoder.md records them.

    python bench/speed/decoder.py [--quick]
"""

import argparse
import time

import numpy as np

from hdl.contract.model import ArmDecoderModel, decode_cycles
from hdl.contract.params import DecoderParams, LearningParams
from firmware.driver import ArmDecoderDriver, Neuron
from sim.cosim.amaranth_backend import AmaranthBus


def latency(neurons, lanes, full=True):
    """Cycles of a decode that creates, one that updates 1 and one that updates 2,
    with the memory's last neuron in use (H = N: a full scan) or not (H = 3 at the end)."""
    p = DecoderParams(neurons=neurons, lanes=lanes)
    drv = ArmDecoderDriver(AmaranthBus(p), p)
    drv.configure(LearningParams(t_ini=0.3))
    out = []
    highs = []
    if full:                                              # in use, never active (T = 0)
        table = drv.read_table()
        table[-1] = Neuron(True, 0, 0xFFFF, [0, 0])
        drv.write_table(table)
    top = neurons if full else 0
    highs.append(top)
    drv.decode([10, 10])                                  # creates neuron 0
    highs.append(max(top, 1))
    out.append(drv.read("CYCLES"))
    drv.decode([11, 10])                                  # inside neuron 0
    out.append(drv.read("CYCLES"))
    highs.append(max(top, 3))
    table = drv.read_table()
    mid = 128 << p.centre_frac
    table[1] = Neuron(True, 1 << p.cw, 0xFFFF, [mid, mid])
    table[2] = Neuron(True, 1 << p.cw, 0xFFFF, [mid, mid])
    drv.write_table(table)
    drv.decode([128, 128])                                # inside neurons 1 and 2
    out.append(drv.read("CYCLES"))
    formula = [decode_cycles(p, u, h) for u, h in zip((0, 1, 2), highs)]
    return out, formula


def model_rate(neurons, stream, steps):
    p = DecoderParams(neurons=neurons, dims=2)
    m = ArmDecoderModel(p)
    rng = np.random.default_rng(0)
    if stream == "uniform":
        xs = rng.integers(0, 256, size=(steps, 2)).tolist()
    else:
        centres = rng.uniform(30, 225, size=(8, 2))
        xs = np.clip(centres[rng.integers(0, 8, steps)] + rng.normal(0, 8, (steps, 2)),
                     0, 255).astype(int).tolist()
    t = time.perf_counter()
    for x in xs:
        m.decode(x)
    dt = time.perf_counter() - t
    return steps / dt, m._used


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="N in {32, 128} only")
    args = ap.parse_args()
    ns = (32, 128) if args.quick else (32, 128, 512)
    print("decode latency, cycles (RTL measured / formula decode_cycles: ceil(H/L) + 8, "
          "+ u + 7 when u > 0), u = neurons updated")
    print("full scan: neuron N-1 in use (H = N); sparse: neurons 0..2 only (H = 0, 1, 3)")
    print(f"{'N':>5} {'L':>3} {'create u=0':>14} {'u=1':>12} {'u=2':>12}   old goal u=1 (N/L+8+1)"
          f"  {'sparse u=0':>10} {'u=1':>5} {'u=2':>5}")
    for n in ns:
        for lanes in (1, 2, 4, 8):
            got, formula = latency(n, lanes)
            assert got == formula, (n, lanes, got, formula)
            sgot, sformula = latency(n, lanes, full=False)
            assert sgot == sformula, (n, lanes, sgot, sformula)
            cells = [f"{g}/{f}" for g, f in zip(got, formula)]
            print(f"{n:>5} {lanes:>3} {cells[0]:>14} {cells[1]:>12} {cells[2]:>12}  "
                  f"{n // lanes + 9:>18}"
                  f"  {sgot[0]:>10} {sgot[1]:>5} {sgot[2]:>5}")
    print()
    print("golden model, online decodes per second (one core), n = 2")
    for n in (32, 128, 512):
        for stream in ("clusters", "uniform"):
            rate, used = model_rate(n, stream, 40000)
            print(f"N={n:<4} {stream:9s} {rate:10,.0f} decodes/s  "
                  f"({used} neurons in use at the end)")


if __name__ == "__main__":
    main()
