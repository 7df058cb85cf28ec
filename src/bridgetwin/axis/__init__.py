"""Bridge axis (alignment): the station/offset/height frame, estimation and reading."""

from bridgetwin.axis.estimate import AxisConfig, estimate_axis
from bridgetwin.axis.frame import AxisFrame, axis_frame
from bridgetwin.axis.read import read_alignment

__all__ = ["AxisConfig", "AxisFrame", "axis_frame", "estimate_axis", "read_alignment"]
