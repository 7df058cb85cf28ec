"""What every synthetic bridge builder returns: :class:`SynthBridge`.

It lives apart from the builders (``bridge`` for the box-girder presets,
``family_bridge`` for the family types) so that each can return it and ``bridge`` can
dispatch to ``family_bridge`` without the two importing each other.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from bridgetwin.axis.frame import AxisFrame, axis_frame
from bridgetwin.core.types import Alignment, ElementMesh


@dataclass(frozen=True, eq=False)
class SynthBridge:
    """A synthetic bridge: its axis, its element meshes and the terrain around it.

    alignment : the axis polyline (deck top centreline), project CRS, metres
    elements : closed, watertight meshes, one per element instance; class names from
        ``bridgetwin.core.classes.DEFAULT_CLASSES`` (box_girder, pier, bearing, ...)
    terrain : the ground as an open height-field surface (class "ground") covering the
        scanned area; not an element, it is clutter for the scan
    params : the parameters it was made from
    pier_stations : station of every pier axis, metres, increasing (pier 1 first)
    support_stations : stations of all bearing lines (abutment, piers, abutment), metres
    design_stations : named stations design templates are cut at (family bridges: "span",
        "post", "pier", "seat", "back_wall", "wing", "approach"), metres; empty for the box-girder presets
    """

    params: object
    alignment: Alignment
    elements: tuple[ElementMesh, ...]
    terrain: ElementMesh
    pier_stations: tuple[float, ...] = ()
    support_stations: tuple[float, ...] = ()
    design_stations: dict[str, float] = field(default_factory=dict)

    def frame(self, step: float = 0.5) -> AxisFrame:
        """The station / offset / height frame of the axis."""
        return axis_frame(self.alignment, step)

    def of_class(self, class_name: str) -> list[ElementMesh]:
        """The element instances of one class, by instance number."""
        return sorted((e for e in self.elements if e.class_name == class_name), key=lambda e: e.instance)

    def counts(self) -> dict[str, int]:
        """Instances per element class."""
        counts: dict[str, int] = {}
        for element in self.elements:
            counts[element.class_name] = counts.get(element.class_name, 0) + 1
        return counts
