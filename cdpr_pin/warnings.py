"""Warning categories of cdpr_pin: every warning the package emits derives from CdprWarning.

Warnings flag input that is valid but probably not what the user meant (a pulley frame
entered with the wrong sign, ...); errors (:mod:`cdpr_pin.exceptions`) flag input that cannot
be used. Filter them by category, e.g.
``warnings.filterwarnings("ignore", category=PulleyFrameWarning)``.
"""

from __future__ import annotations

__all__ = ["CdprWarning", "PulleyFrameWarning"]


class CdprWarning(UserWarning):
    """Root of all cdpr_pin warnings."""


class PulleyFrameWarning(CdprWarning):
    """A pulley frame that is probably entered with a wrong sign (see docs/any_robot.md)."""
