"""A fixed-grid decoder: the baseline the paper argues against (Sec. III).

A critic-actor whose decoder "divides the inputs into fixed regions cannot modify the
boundaries": :class:`FixedGridDecoder` is that decoder, behind the ARM decoder's
register map so that the firmware's driver, templates and checkpoints run on it
unchanged. Each normalised input ``S_i in 0..2**W - 1`` (the same normaliser as the
ARM decoder's) falls into one of ``cells`` regions of equal size; the region of the
input vector is the one active neuron::

    j = sum_i floor(S_i * cells / 2**W) * cells**i

Nothing is created, pruned or moved: every neuron ``j < cells**n`` is valid from the
start with T and Pr zero, and a decode reports ``active = (j,)``, ``used = cells**n``.
It is a model only (no RTL): a baseline of the learning, not a design.
"""

from .errors import MbaError
from .model import ArmDecoderModel, DecodeResult
from .params import DecoderParams

__all__ = ["FixedGridDecoder", "grid_cells"]


def grid_cells(cells, dims):
    """Neurons a grid of ``cells`` regions per input over ``dims`` inputs needs."""
    return cells ** dims


class FixedGridDecoder(ArmDecoderModel):
    """Fixed partition of the normalised inputs into ``cells**dims`` equal regions.

    Parameters
    ----------
    params : DecoderParams
        ``params.neurons`` must be at least ``cells ** params.dims``.
    cells : int
        Regions per input, 1 to ``2**params.width``.
    learning : LearningParams, optional
        As for :class:`~hdl.contract.model.ArmDecoderModel` (unused by the decode).
    """

    def __init__(self, params=None, *, cells, learning=None):
        p = params or DecoderParams()
        if isinstance(cells, bool) or not isinstance(cells, int) or \
                not 1 <= cells <= (1 << p.width):
            raise MbaError(f"grid cells = {cells!r} is not allowed; allowed: an integer "
                           f"1..{1 << p.width} (2**width)")
        need = grid_cells(cells, p.dims)
        if need > p.neurons:
            raise MbaError(f"a grid of {cells} cells per input over {p.dims} inputs needs "
                           f"{need} neurons; the decoder has {p.neurons}")
        self.cells = cells
        super().__init__(p, learning=learning)

    def clear(self):
        """Every region's neuron valid (and nothing else): the partition is fixed."""
        super().clear()
        n = grid_cells(self.cells, self.params.dims)
        self.valid[:n] = True
        self._used = n
        self._top = n

    def reset(self):
        super().reset()
        self.clear()

    def region(self, s):
        """Index of the region of the normalised inputs ``s``."""
        g, w = self.cells, self.params.width
        j = 0
        for i, v in enumerate(s):
            j += ((v * g) >> w) * g ** i
        return j

    def decode(self, raw=None):
        j = self.region(self.normalised(raw))
        self.decodes = (self.decodes + 1) & 0xFFFFFFFF
        self.last = DecodeResult((j,), None, None, False, self._used, 0)
        self.done = True
        return self.last
