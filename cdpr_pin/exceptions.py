"""Exception hierarchy of cdpr_pin: every error the package raises derives from CdprError."""

from __future__ import annotations

from typing import Any

from numpy.typing import ArrayLike


class CdprError(Exception):
    """Root of all cdpr_pin errors."""


class RobotDescriptionError(CdprError, ValueError):
    """Malformed or inconsistent robot description (URDF, pulley YAML, Bologna JSON)."""


class FrameNotFound(RobotDescriptionError):
    """A frame named in the pulley description does not exist in the URDF model."""

    def __init__(self, name: str, frames: list[str]) -> None:
        self.name = name
        self.frames = list(frames)
        super().__init__(f"frame {name!r} not found in the model; available frames: {self.frames}")


class ParametrizationError(CdprError, ValueError):
    """Unknown orientation parametrization or bad angle input."""


class SingularPoseError(CdprError):
    """The pose is singular for the requested quantity (e.g. cable through the swivel axis)."""


class SlackCableError(CdprError):
    """A cable would need a non-positive tension (it is slack)."""

    def __init__(self, message: str, tensions: ArrayLike | None = None) -> None:
        self.tensions = tensions
        super().__init__(message)


class ConvergenceError(CdprError):
    """An iterative solver did not converge; `diagnostics` holds what it reached."""

    def __init__(self, message: str, diagnostics: Any = None) -> None:
        self.diagnostics = diagnostics
        super().__init__(message)


class LogFormatError(CdprError, ValueError):
    """A measurement log (CSV) is malformed: missing columns, NaN values, bad segments."""


class ConfigurationError(CdprError, ValueError):
    """Invalid user options (bad grid, unknown method, inconsistent sizes)."""


class NotAnEquilibriumError(CdprError, ValueError):
    """A pose given as an equilibrium is not one (``residual`` [N, N m] above tolerance)."""

    def __init__(self, message: str, residual: ArrayLike | float | None = None) -> None:
        self.residual = residual
        super().__init__(message)


class UnstableEquilibriumError(CdprError):
    """The equilibrium is not stable (reduced stiffness not positive definite)."""

    def __init__(self, message: str, eigenvalues: ArrayLike | None = None) -> None:
        self.eigenvalues = eigenvalues
        super().__init__(message)


class OutputError(CdprError, ValueError):
    """An output path cannot be written (missing folder, a file where a folder is expected,
    another run's files in the way); raised before any long computation."""


class DataInconsistentError(CdprError):
    """The data are inconsistent with the model beyond the documented threshold (e.g. a
    misfit far above its degrees of freedom); the CLI exits with status 3."""
