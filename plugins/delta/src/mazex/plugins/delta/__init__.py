"""The ``delta`` communication model: ``broadcast``'s knowledge flow, paying only what is new.

Who talks, and what each exchange copies, are exactly broadcast's (so rounds, moves and coverage
are broadcast's run for run). Only the bill differs: an ordered pair ``(a, b)``'s exchange costs
``header_bits + 2 * cells``, ``cells`` being the cells ``a`` did not know and copied from ``b`` (2
bits a cell, as broadcast pays, agent marks included), instead of ``2 * rows * cols``. With the
default header (64 bits) a pair never costs more than broadcast's on a grid of 9 x 9 or more: at
most every interior cell is new, and the wall ring is known from the start.
"""

import numpy as np

from mazex.core import Param, hookimpl
from mazex.kernels.protocol import form_if_unchanged
from mazex.plugins.broadcast import Broadcast


def exchange_counting(known: np.ndarray, pos: np.ndarray, link: np.ndarray,
                      active: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The map exchange of :func:`mazex.kernels.exchange_maps` (SPEC 4.5: marks forgotten, own
    cells marked, then every ordered pair ``(a, b)`` with ``link``, ``a`` the outer loop, ``a``
    copying ``b``'s values into its unknown cells and marking both cells), in place on ``known``
    ``(B, A, H, W)``, counting as it goes.

    :returns: ``(pairs, cells)``, ``(B,)`` int64 each: the ordered pairs that exchanged, and the
        cells their receivers copied (cells unknown to ``a`` and known to ``b`` at that moment).
    """
    b_count, agents = known.shape[:2]
    pairs = np.zeros(b_count, dtype=np.int64)
    cells = np.zeros(b_count, dtype=np.int64)
    rows = np.nonzero(np.asarray(active, dtype=bool))[0]
    if not len(rows):
        return pairs, cells
    k = known[rows]
    p = pos[rows]
    every = np.arange(len(rows))
    k[k == 2] = 0
    for a in range(agents):
        k[every, a, p[:, a, 0], p[:, a, 1]] = 2
    for a in range(agents):
        for b in range(agents):
            if a == b:
                continue
            sub = np.nonzero(link[rows, a, b])[0]
            if not len(sub):
                continue
            ka, kb = k[sub, a], k[sub, b]
            gain = (ka == -1) & (kb != -1)
            ka[gain] = kb[gain]
            ka[np.arange(len(sub)), p[sub, a, 0], p[sub, a, 1]] = 2
            ka[np.arange(len(sub)), p[sub, b, 0], p[sub, b, 1]] = 2
            k[sub, a] = ka
            cells[rows[sub]] += gain.reshape(len(sub), -1).sum(axis=1)
            pairs[rows[sub]] += 1
    known[rows] = k
    return pairs, cells


class Delta(Broadcast):
    name = "delta"
    summary = "broadcast's exchange, paying header_bits plus 2 bits per cell the receiver did not know"
    params_spec = Broadcast.params_spec + (
        Param("header_bits", 64, int, "bits of every message's fixed header",
              check=lambda v: v >= 0, check_doc="at least 0"),
    )

    def setup(self, rows: int, cols: int) -> None:
        super().setup(rows, cols)
        self.header_bits = int(self.params["header_bits"])

    def kernel_form(self):
        from mazex.plugins.delta.kernel import DeltaKernel

        return form_if_unchanged(self, Delta, ("exchange", "in_range"), DeltaKernel)

    def exchange(self, known: np.ndarray, pos: np.ndarray, active: np.ndarray) -> np.ndarray:
        pairs, cells = exchange_counting(known, pos, self.in_range(pos), active)
        return pairs * self.header_bits + 2 * cells


@hookimpl
def register_comm_models(register):
    register(Delta)
