"""Exceptions of the toolkit.

Every exception subclasses :class:`SetFusionError` and also a built-in, so callers may catch
either (``except ValueError`` keeps working), as python-control does.
"""

from __future__ import annotations


class SetFusionError(Exception):
    """Base class of every error raised by the toolkit."""


class ValidationError(SetFusionError, ValueError):
    """An argument has a wrong value; the message names it, the expected and the found value."""


class ShapeError(ValidationError):
    """An array argument has the wrong shape ("expected (n, n), found ...")."""


class InfeasibleError(SetFusionError, ValueError):
    """A set operation was asked for a set that is empty.

    Fusion itself never raises this for an empty intersection (that is a normal outcome,
    reported as :attr:`setfusion.FusionStatus.EMPTY`); it is raised when a caller asks for
    the ellipsoid of an empty result.
    """


class SolverError(SetFusionError, RuntimeError):
    """A numerical solver failed or returned a status that is not optimal.

    Always raised ``from`` the solver's own exception (if any), with the solver's status.
    """

    def __init__(self, message: str, *, status: str | None = None) -> None:
        super().__init__(message)
        self.status = status


class ConfigError(SetFusionError, ValueError):
    """A configuration or data file is malformed; the message gives the key path."""
