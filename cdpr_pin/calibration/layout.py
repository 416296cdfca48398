"""Named global parameters of the calibration (the unknowns shared by all samples).

==================  =========  ======  ==========================================================
block               size       unit    meaning (residual rows it enters)
==================  =========  ======  ==========================================================
``l0``              n          m       lengths at the first reading (length rows, -1)
``sigma0``          n          rad     swivel angles at row 0: incremental encoders, or the
                                       biases of absolute ones (swivel rows, -1)
``mount``           2 or 3     rad     inclinometer mount ``R_PI = R_0 exp([a]x)`` (roll, pitch)
``lag``             1          s       inclinometer delay against the encoders (roll, pitch, yaw)
``yaw_offset``      1          rad     heading reference of the AHRS yaw (yaw row)
``compliance``      n          m/N     cable stretch ``c (tau - tau_ref)`` (length rows)
``length_scale``    n          -       winch transmission-ratio error ``s dl`` (length rows)
``pulleys``         3n         m       pulley positions D_i, world axes (length, swivel rows)
``anchors``         3n         m       anchor positions A_i, platform axes (length, swivel rows)
``cog``             3          m       COG offset from the description (equilibrium rows)
``tension_offsets`` n          N       load-cell offsets ``tau = tau_true + b`` (equilibrium rows)
``tension_scales``  n          -       load-cell scale errors ``tau_true = tau - b - s tau`` (idem)
``segment_changes`` (S-1) n    m       true length change of segments 1..S-1 (length rows of
                                       their samples: *local* columns), prior = measured dl
==================  =========  ======  ==========================================================

Each block may carry a Gaussian prior ``(mean, sd)`` (arrays broadcast over the block): the
nuisances get weak physical priors (a mount within degrees, a lag within tens of ms, the
geometry within millimetres of its drawing) that act only where the data say nothing;
tape-measure references of cable lengths are priors on ``l0``.

Storage: ``g = [common blocks..., segment_changes]``. A sample touches every common column
and the n local columns of its own segment (none for segment 0), so its global Jacobian is
stored compactly, (m, q) with ``q = G_common + n_local`` and the column indices of
:meth:`GlobalLayout.columns` (segment-0 samples point their local columns to a dummy index
``G``, with zero entries).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: display unit of each block: (factor from SI, unit)
UNITS = {"l0": (1e3, "mm"), "sigma0": (np.degrees(1.0), "deg"), "mount": (np.degrees(1.0), "deg"),
         "lag": (1e3, "ms"), "yaw_offset": (np.degrees(1.0), "deg"),
         "compliance": (1e6, "um/N"), "length_scale": (1e6, "ppm"), "pulleys": (1e3, "mm"),
         "anchors": (1e3, "mm"), "cog": (1e3, "mm"), "tension_offsets": (1.0, "N"),
         "tension_scales": (100.0, "%"),
         "segment_changes": (1e3, "mm")}  # fmt: skip
ORDER = ("l0", "sigma0", "mount", "lag", "yaw_offset", "compliance", "length_scale", "pulleys",
         "anchors", "cog", "tension_offsets", "tension_scales")  # fmt: skip
LOCAL = "segment_changes"


@dataclass(frozen=True)
class Block:
    """One named block of globals: size, prior (mean, sd) or None, component labels."""

    name: str
    size: int
    prior: tuple | None = None  # (mean (size,), sd (size,)) [SI]
    labels: tuple[str, ...] = ()

    def component(self, i: int) -> str:
        return f"{self.name}[{self.labels[i] if self.labels else i}]"


@dataclass(frozen=True)
class GlobalLayout:
    """The estimated blocks (common first, then the local segment changes)."""

    blocks: tuple[Block, ...]
    n_cables: int
    n_segments: int = 1
    local: bool = False  # segment changes estimated
    local_prior: tuple | None = None  # (mean (S-1, n), sd (S-1, n)) of the segment changes
    held: dict = field(default_factory=dict)  # values of blocks that are not estimated

    @property
    def common_size(self) -> int:
        return int(sum(b.size for b in self.blocks))

    @property
    def local_size(self) -> int:
        return (self.n_segments - 1) * self.n_cables if self.local else 0

    @property
    def size(self) -> int:
        return self.common_size + self.local_size

    @property
    def q(self) -> int:
        """Columns of a sample's compact global Jacobian."""
        return self.common_size + (self.n_cables if self.local else 0)

    def slices(self) -> dict:
        out, start = {}, 0
        for b in self.blocks:
            out[b.name] = slice(start, start + b.size)
            start += b.size
        if self.local:
            out[LOCAL] = slice(start, start + self.local_size)
        return out

    def block(self, name: str) -> Block | None:
        return next((b for b in self.blocks if b.name == name), None)

    def has(self, name: str) -> bool:
        return name in self.slices()

    def names(self) -> list[str]:
        """One label per estimated component, e.g. ``l0[2]``, ``segment_changes[s3, 1]``."""
        out = [b.component(i) for b in self.blocks for i in range(b.size)]
        if self.local:
            n = self.n_cables
            out += [f"{LOCAL}[s{s}, {i}]" for s in range(1, self.n_segments) for i in range(n)]
        return out

    def unpack(self, g: np.ndarray) -> dict:
        """name -> value (held blocks included; segment changes as (S, n) with row 0 = 0)."""
        out = dict(self.held)
        for name, sl in self.slices().items():
            out[name] = np.asarray(g[sl], dtype=float)
        if self.local:
            out[LOCAL] = np.vstack([np.zeros(self.n_cables), out[LOCAL].reshape(-1, self.n_cables)])
        return out

    def pack(self, values: dict) -> np.ndarray:
        g = np.zeros(self.size)
        for name, sl in self.slices().items():
            v = np.asarray(values[name], dtype=float)
            g[sl] = v[1:].ravel() if name == LOCAL else v
        return g

    def columns(self, segment: np.ndarray) -> np.ndarray:
        """(N, q) global column of each compact Jacobian column of every sample."""
        N, Gc = len(segment), self.common_size
        common = np.broadcast_to(np.arange(Gc), (N, Gc))
        if not self.local:
            return np.ascontiguousarray(common)
        n = self.n_cables
        local = Gc + (segment[:, None] - 1) * n + np.arange(n)[None, :]
        local = np.where(segment[:, None] > 0, local, self.size)  # dummy column G
        return np.hstack([common, local])

    def natural_scale(self) -> np.ndarray:
        """(G,) one display unit of every component in SI (1 mm, 1 deg, 1 ms, 1 um/N ...)."""
        out = [np.full(b.size, 1.0 / UNITS[b.name][0]) for b in self.blocks]
        if self.local:
            out.append(np.full(self.local_size, 1e-3))
        return np.concatenate(out) if out else np.zeros(0)

    def prior_rows(self, g: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
        """Weighted prior residuals (k,), their Jacobian (k, G) (diagonal: as values and
        column indices) and the prior row names."""
        res, cols, weights, names = [], [], [], []
        sl = self.slices()
        for b in self.blocks:
            if b.prior is None:
                continue
            mean, sd = (np.broadcast_to(np.asarray(v, dtype=float), (b.size,)) for v in b.prior)
            use = np.isfinite(sd)
            s = sl[b.name]
            res.append(((g[s] - mean) / sd)[use])
            cols.append(np.arange(s.start, s.stop)[use])
            weights.append((1.0 / sd)[use])
            names += [f"prior {b.component(i)}" for i in np.flatnonzero(use)]
        if self.local and self.local_prior is not None:
            mean, sd = (np.asarray(v, dtype=float).ravel() for v in self.local_prior)
            use = np.isfinite(sd)
            s = sl[LOCAL]
            res.append(((g[s] - mean) / sd)[use])
            cols.append(np.arange(s.start, s.stop)[use])
            weights.append((1.0 / sd)[use])
            n = self.n_cables
            names += [f"dl_{j % n + 1}[s{j // n + 1}]" for j in np.flatnonzero(use)]
        if not res:
            return np.zeros(0), np.zeros(0, dtype=int), np.zeros(0), []
        return np.concatenate(res), np.concatenate(cols), np.concatenate(weights), names

    def display(self, values: np.ndarray) -> dict:
        """Block name -> values in display units (``values`` (G,) in SI)."""
        out = {}
        for name, s in self.slices().items():
            out[name] = np.asarray(values[s]) * UNITS[name][0]
        return out
