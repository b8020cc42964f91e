"""Fusion of ellipsoids with strips: closed form, the paper's Deller form, SDP and exact."""

from .closed_form import parallel_cut
from .result import Certificate, FusionResult, FusionStatus

__all__ = ["Certificate", "FusionResult", "FusionStatus", "parallel_cut"]
