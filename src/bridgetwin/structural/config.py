"""Options of the structural stage, grouped by subject, with their bounds.

All values SI: metres, newtons, pascals. Traffic values are those of EN 1991-2 load model 1
(LM1) with the recommended adjustment factors alpha = 1.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from bridgetwin.core.errors import ParameterError

GRAVITY = 9.80665  # m/s2


@dataclass(frozen=True)
class DiscretisationOptions:
    """How the physical model is cut into members.

    segments_per_span : deck members between two support lines (>= 2)
    column_segments : members along a pier (>= 1), each with its own section
    support_line_tolerance : bearings closer than this in station form one support line, m
    bearing_search : how far (plan and height) a bearing may be from what it stands on, m
    section_mesh_elements : target finite elements of a cross-section mesh (sectionproperties)
    skip_unsupported_bearings : leave out (with a note) a bearing that stands on nothing,
        e.g. a fragment of a reconstruction; False makes it an error
    """

    segments_per_span: int = 8
    column_segments: int = 2
    support_line_tolerance: float = 2.5
    bearing_search: float = 1.0
    section_mesh_elements: int = 300
    skip_unsupported_bearings: bool = True

    def __post_init__(self) -> None:
        if self.segments_per_span < 2:
            raise ParameterError(f"segments_per_span must be >= 2, got {self.segments_per_span}")
        if self.column_segments < 1:
            raise ParameterError(f"column_segments must be >= 1, got {self.column_segments}")
        for name in ("support_line_tolerance", "bearing_search"):
            if not getattr(self, name) > 0:
                raise ParameterError(f"{name} must be > 0 metres, got {getattr(self, name)}")
        if self.section_mesh_elements < 20:
            raise ParameterError(f"section_mesh_elements must be >= 20, got {self.section_mesh_elements}")


@dataclass(frozen=True)
class TrafficOptions:
    """EN 1991-2 LM1: a tandem (two axles ``axle_spacing`` apart) and a UDL per notional
    lane of ``lane_width``; the remaining area carries ``residual_udl``.

    tandem_axle_loads : axle load of the tandem of lane 1, 2, 3 ..., N (lanes beyond: 0)
    lane_udl : UDL of lane 1, 2, 3 ..., N/m2 (lanes beyond the list take the last value)
    residual_udl : UDL of the remaining area, N/m2
    lane_width : notional lane width, m
    axle_spacing : tandem axle spacing along the axis, m
    """

    tandem_axle_loads: tuple[float, ...] = (300e3, 200e3, 100e3)
    lane_udl: tuple[float, ...] = (9.0e3, 2.5e3, 2.5e3)
    residual_udl: float = 2.5e3
    lane_width: float = 3.0
    axle_spacing: float = 1.2

    def __post_init__(self) -> None:
        if not self.lane_width > 0 or not self.axle_spacing > 0:
            raise ParameterError("traffic: lane_width and axle_spacing must be > 0 metres")
        if not self.lane_udl or any(v < 0 for v in (*self.lane_udl, *self.tandem_axle_loads, self.residual_udl)):
            raise ParameterError("traffic: loads must be >= 0 and lane_udl must not be empty")

    def lanes(self, carriageway: float) -> int:
        """Number of notional lanes on a carriageway ``carriageway`` metres wide (>= 1)."""
        return max(1, int(carriageway // self.lane_width))

    def line_udl(self, carriageway: float) -> float:
        """UDL summed across the carriageway, N/m along the axis."""
        n = self.lanes(carriageway)
        lanes = sum(self.lane_udl[min(i, len(self.lane_udl) - 1)] * self.lane_width for i in range(n))
        rest = max(carriageway - n * self.lane_width, 0.0) * self.residual_udl
        return lanes + rest

    def tandem_axle(self, carriageway: float) -> float:
        """One axle of all lanes' tandems side by side, N (the beam model sums the lanes)."""
        n = self.lanes(carriageway)
        return float(sum(self.tandem_axle_loads[:n]))


@dataclass(frozen=True)
class StructuralOptions:
    """Everything ``analyse`` and ``export ifc4`` need besides the model."""

    mesh: DiscretisationOptions = field(default_factory=DiscretisationOptions)
    traffic: TrafficOptions = field(default_factory=TrafficOptions)
    rigid_factor: float = 100.0  # rigid links: this times the stiffest deck section
