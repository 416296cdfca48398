"""Observability of the globals: rank, singular values and weak directions, natural units.

With the poses profiled out the information of the globals is S (G, G) (data and priors).
Its columns are scaled to natural units (1 mm, 1 deg, 1 ms, 1 um/N, ...: the display units
of :mod:`.layout`), ``S_n = D S D`` with ``D = diag(unit)``, so that singular values compare
across parameter types: moving one natural unit along a direction of singular value s raises
chi-square by s^2. s < 1 per mm means a few mm of l0 change chi-square by less than 1: the
sd there comes from the model, not the noise. The rank counts s > 1e-6 s_max (relative; a
rank below G means some globals are not observable from the log at all). The weakest
directions are named by their largest components, e.g. ``l0 (+0.53, +0.53, -0.47, -0.46)``
on a robot whose swivel axes are all parallel: a common shift of the platform along those
axes is seen only through the curvature of the length manifold.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cdpr_pin.calibration.layout import GlobalLayout

RANK_RTOL = 1e-6


@dataclass(frozen=True)
class Observability:
    """Rank and weak directions of the globals.

    singular_values : (G,) descending, of ``sqrt(D S D)`` (natural units).
    directions : (G, G) columns = right singular vectors (natural units), same order.
    names : (G,) component names (``l0[1]``, ``mount[pitch]``, ...).
    """

    rank: int
    n_globals: int
    singular_values: np.ndarray
    directions: np.ndarray
    names: tuple[str, ...]

    @property
    def well_posed(self) -> bool:
        return self.rank == self.n_globals

    def weakest(self, count: int = 3, top: int = 4) -> list[str]:
        """Text of the ``count`` weakest directions, e.g. ``s=0.345 per unit: l0 (+0.53,
        +0.53, -0.47, -0.46)``: components grouped by block, blocks by weight."""
        out = []
        for j in range(1, min(count, len(self.singular_values)) + 1):
            v = self.directions[:, -j]
            out.append(
                f"s={self.singular_values[-j]:.3g}: {describe_direction(v, self.names, top)}"
            )
        return out

    def summary(self) -> str:
        sv = " ".join(f"{s:.3g}" for s in self.singular_values)
        lines = [f"rank {self.rank}/{self.n_globals}; singular values (natural units) {sv}"]
        return "\n".join(lines + ["weak direction " + w for w in self.weakest()])

    def to_dict(self) -> dict:
        return {"rank": self.rank, "n_globals": self.n_globals,
                "singular_values": self.singular_values, "names": list(self.names),
                "weakest": self.weakest()}  # fmt: skip


def describe_direction(v: np.ndarray, names: Sequence[str], top: int = 4) -> str:
    """``l0 (+0.53, +0.53, -0.47, -0.46), compliance[4] +0.05``: a block whose components
    all matter is printed as a vector, else its largest components by name."""
    v = np.asarray(v, dtype=float)
    v = v * np.sign(v[np.argmax(np.abs(v))])
    blocks: dict[str, list[int]] = {}
    for i, name in enumerate(names):
        blocks.setdefault(name.split("[")[0], []).append(i)
    parts = []
    order = sorted(blocks, key=lambda b: -float(np.sum(v[blocks[b]] ** 2)))
    for b in order:
        idx = blocks[b]
        weight = float(np.sum(v[idx] ** 2))
        if weight < 0.01:
            continue
        if len(idx) <= 4 and np.all(np.abs(v[idx]) > 0.1):
            parts.append(f"{b} (" + ", ".join(f"{v[i]:+.2f}" for i in idx) + ")")
        else:
            big = sorted(idx, key=lambda i: -abs(v[i]))[:top]
            parts += [f"{names[i]} {v[i]:+.2f}" for i in big if abs(v[i]) > 0.05]
    return ", ".join(parts) if parts else "(none)"


def observability(layout: GlobalLayout, S: np.ndarray) -> Observability:
    """:class:`Observability` of the information matrix S (G, G) (module docstring)."""
    D = layout.natural_scale()
    Sn = S * D[:, None] * D[None, :]
    U, s2, _ = np.linalg.svd(0.5 * (Sn + Sn.T))
    s = np.sqrt(np.clip(s2, 0.0, None))
    rank = int(np.sum(s > RANK_RTOL * s[0])) if len(s) and s[0] > 0 else 0
    return Observability(rank, len(s), s, U, tuple(layout.names()))
