"""Soak: long seeded random streams, RTL against the golden model, counting mismatches.

Run by ``bench/soak/rtl.py`` (not in CI). Each stream resets the decoder, draws random
learning constants and a random mix of clusters and noise, and decodes in lockstep
with the model; a mismatch ends its stream and is counted. Writes a JSON summary to
``$MBA_SOAK_OUT``. On a coprocessor (``$MBA_SOAK_DECODERS`` > 1), each stream runs on
one of its decoders, drawn at random, through that decoder's window.
"""

import json
import os
import random
import time

import cocotb

from hdl.contract.regmap import WINDOW_BYTES
from tests.support.decoder_cases import cluster_stream, random_learning
from tests.support.lockstep import EVENTS, Lockstep, Mismatch
from sim.cosim.runner import params_from_env
from sim.cosim.testbench import BlockingBus, DecoderTestbench, run_sync

PARAMS = params_from_env()


@cocotb.test()
async def soak(dut):
    decodes_wanted = int(os.environ.get("MBA_SOAK_DECODES", "10000"))
    decoders = int(os.environ.get("MBA_SOAK_DECODERS", "1"))
    seed = int(os.environ.get("MBA_SOAK_SEED", "1"))
    rng = random.Random(seed)
    tb = DecoderTestbench(dut)
    await tb.start()
    summary = {"params": PARAMS.to_dict(), "seed": seed, "decodes": 0, "streams": 0,
               "mismatches": 0, "first_mismatch": None, "events": dict.fromkeys(EVENTS, 0),
               "per_decoder": [0] * decoders}
    t0 = time.perf_counter()
    while summary["decodes"] < decodes_wanted:
        await tb.reset()
        length = min(rng.randrange(200, 3000), decodes_wanted - summary["decodes"])
        stream_seed = rng.randrange(1 << 30)
        base = rng.randrange(decoders) * WINDOW_BYTES if decoders > 1 else 0

        def run(stream_seed=stream_seed, length=length, base=base):
            r = random.Random(stream_seed)
            ls = Lockstep.with_model(PARAMS, {"rtl": BlockingBus(tb)}, bases={"rtl": base})
            ls.configure(random_learning(r))
            try:
                for x in cluster_stream(PARAMS, r, length, centres=r.choice([2, 5, 20, 60]),
                                        spread=r.choice([0.01, 0.03, 0.1])):
                    ls.decode(x)
                ls.table()
                return ls, None
            except Mismatch as exc:
                return ls, str(exc)

        ls, err = await run_sync(run)
        summary["decodes"] += ls.steps
        summary["per_decoder"][base // WINDOW_BYTES] += ls.steps
        summary["streams"] += 1
        for k, v in ls.events.items():
            summary["events"][k] += v
        if err:
            summary["mismatches"] += 1
            summary["first_mismatch"] = summary["first_mismatch"] or f"stream {stream_seed}: {err}"
            if ls.steps == 0:
                break
    summary["wall_s"] = time.perf_counter() - t0
    summary["decodes_per_s"] = summary["decodes"] / summary["wall_s"]
    with open(os.environ["MBA_SOAK_OUT"], "w") as f:
        json.dump(summary, f, indent=1)
    assert summary["mismatches"] == 0, summary["first_mismatch"]
