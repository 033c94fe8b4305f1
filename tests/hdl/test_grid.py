"""The fixed-grid decoder (hdl/contract/grid.py): the baseline behind the ARM map."""

import pytest

from firmware.driver import ArmDecoderDriver
from hdl.contract.errors import MbaError
from hdl.contract.grid import FixedGridDecoder
from hdl.contract.model import normalise
from hdl.contract.params import DecoderParams

P = DecoderParams(neurons=64, dims=2)


def naive_region(s, cells, width):
    """The region by search over the boundaries, not by the formula."""
    j = 0
    for i, v in enumerate(s):
        bounds = [k * (1 << width) / cells for k in range(cells + 1)]
        cell = next(k for k in range(cells) if bounds[k] <= v < bounds[k + 1])
        j += cell * cells ** i
    return j


@pytest.mark.parametrize("cells", [1, 3, 8])
def test_every_input_lands_in_its_region_over_the_bus(cells):
    dec = FixedGridDecoder(P, cells=cells)
    drv = ArmDecoderDriver(dec, P)
    ranges = ((-90, 90), (-40, 40))
    drv.configure(ranges=ranges)
    drv.clear()
    seen = set()
    for a in range(-100, 101, 7):
        for b in range(-45, 46, 5):
            res = drv.decode([a, b])
            s = [normalise(x, off, k, P.width)
                 for x, off, k in zip((a, b), dec.norm_offset, dec.norm_scale)]
            assert res.active == (naive_region(s, cells, P.width),)
            assert res.created is None and res.pruned is None and not res.full
            assert res.used == cells * cells
            seen.add(res.active[0])
    assert seen == set(range(cells * cells))     # the ranges reach every region


def test_the_partition_never_moves():
    dec = FixedGridDecoder(P, cells=4)
    before = [dec.neuron(j) for j in range(P.neurons)]
    for x in range(0, 255, 3):
        dec.decode([x, 255 - x])
    assert [dec.neuron(j) for j in range(P.neurons)] == before
    assert sum(dec.neuron(j)[0] for j in range(P.neurons)) == 16


@pytest.mark.parametrize("cells, words", [(0, "allowed: an integer 1..256"),
                                          (True, "allowed: an integer"),
                                          (9, "needs 81 neurons; the decoder has 64")])
def test_bad_grids_are_one_clear_error(cells, words):
    with pytest.raises(MbaError, match=words):
        FixedGridDecoder(P, cells=cells)
