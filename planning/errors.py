"""Errors of the planner.

:class:`PlanningError` is raised when a planning query has no answer for reasons of the
problem itself (start or goal in collision, goal unreachable); bad arguments raise the
toolkit's :class:`~setfusion.errors.ValidationError` / :class:`~setfusion.errors.ShapeError`.
"""

from __future__ import annotations

from setfusion.errors import SetFusionError


class PlanningError(SetFusionError, ValueError):
    """A planning query cannot be answered (configuration in collision, goal unreachable).

    Attributes
    ----------
    reason : str
        A short machine-readable reason: ``"start_in_collision"``, ``"goal_in_collision"``,
        ``"start_not_connected"``, ``"goal_not_connected"`` or ``"unreachable"``.
    """

    def __init__(self, message: str, *, reason: str) -> None:
        super().__init__(message)
        self.reason = reason
