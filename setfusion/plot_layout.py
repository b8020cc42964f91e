"""Figure layout helpers shared by the plotting modules (legends outside the data).

Nothing here draws data; no algorithm imports this module.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from .errors import ValidationError

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = ["outside_legend"]


def outside_legend(ax: Axes, *, fontsize: float = 8.0, loc: str = "right", **kwargs: Any) -> None:
    """Put ``ax``'s legend outside the axes: ``"right"`` of them or ``"below"`` them.

    Replaces a legend drawn inside (e.g. by another plotting function), so that it never
    covers the data. Extra keyword arguments go to ``Axes.legend`` (e.g. ``ncols``).
    """
    handles, labels = ax.get_legend_handles_labels()
    if not handles:
        return
    kw: dict[str, Any] = {"fontsize": fontsize, "frameon": False, **kwargs}
    if loc == "below":
        ax.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, -0.14), **kw)
    elif loc == "right":
        ax.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.02, 1.0),
                  borderaxespad=0.0, **kw)
    else:
        raise ValidationError(f"loc: expected 'right' or 'below', found {loc!r}")
