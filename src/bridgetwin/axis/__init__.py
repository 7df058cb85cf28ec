"""Bridge axis (alignment): the station/offset/height frame, estimation and reading."""

from bridgetwin.axis.frame import AxisFrame, axis_frame

__all__ = ["AxisFrame", "axis_frame"]
