"""Soak of the serial link under faults (``docs/serial.md``): the closed loop over the
board top's UART bridge through a line that drops, flips, duplicates or inserts a
byte at ``--rate`` per byte in each direction and holds every ``--delay-every``-th
reply past the host's timeout, until the host has made ``--accesses`` register
accesses; then the audit (``sim.cosim.faults.audit``): every read and response the
host got replayed against golden models, every register and table word of the board
read over a clean line and compared.

    python bench/soak/serial_faults.py [--accesses 100000] [--rate 1e-3]
                                       [--delay-every 500] [--sim verilator]
                                       [--divisor 4] [--seed 1]

One cocotb simulation (:mod:`sim.cosim.fault_job`) of the paper's agent
(five decoders of 128 neurons), episodes of ``two_rooms`` one after another (seeds
counting up from ``--seed``, learning on). Prints the accesses, frames, retries by
cause, the faults injected by kind and direction, the audit's verdict and the wall
time; the exit status is 0 only if the run recovered from every fault and the audit
found nothing wrong.
"""

import argparse
import json
import sys
import tempfile
import time

from sim.cosim.fault_job import run_fault_job


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--accesses", type=int, default=100_000)
    ap.add_argument("--rate", type=float, default=1e-3)
    ap.add_argument("--delay-every", type=int, default=500)
    ap.add_argument("--sim", default="verilator", choices=("icarus", "verilator"))
    ap.add_argument("--divisor", type=int, default=4)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    faults = {"rate": args.rate, "delay_every": args.delay_every, "seed": args.seed}
    t = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="mba-soak-serial-") as tmp:
        rec = run_fault_job(tmp, {"soak": (faults, 1.0, "recovered",
                                           {"accesses": args.accesses})},
                            steps=None, sim=args.sim, divisor=args.divisor,
                            seed=args.seed)["soak"]
    wall = time.perf_counter() - t
    link, done = rec["link"], rec["faults_done"]
    print(json.dumps(rec, indent=1))
    print(f"\n{args.sim}, D = {args.divisor}, byte fault rate {args.rate:g} each way, "
          f"every {args.delay_every}th reply held past the timeout")
    print(f"ended: {rec['ended']} {rec.get('error', '')}")
    print(f"accesses {rec['accesses']:,} in {rec.get('episodes', '-')} episodes, "
          f"{rec.get('steps_run', '-')} steps; frames {link['frames']:,}, "
          f"sent {link['sends']:,} (retries {link['retries']:,}: {link['timeouts']} "
          f"no reply, {link['naks']} NAK, {link['bad_replies']} bad reply; "
          f"{link['stale']} stale replies skipped)")
    print(f"line bytes: {link['bytes_out']:,} to the board, {link['bytes_in']:,} back")
    for way in ("to_board", "to_host"):
        print(f"faults {way}: " + ", ".join(f"{k} {v}" for k, v in done[way].items()))
    print(f"replies held: {done['delayed']}")
    verdict = ("every read, response, register and table word as the models'; wrong "
               "writes: 0" if rec["audit"]["ok"] else rec["audit"]["problem"])
    print(f"audit: {verdict} ({rec['journal']:,} journalled operations)")
    print(f"wall: {wall:.0f} s ({rec['accesses'] / rec['wall_s']:.0f} accesses/s in the run)")
    return 0 if rec["ended"] == "recovered" and rec["audit"]["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
