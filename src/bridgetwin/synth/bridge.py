"""A parametric reinforced-concrete box-girder road bridge with ground truth."""

from __future__ import annotations

from dataclasses import dataclass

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
    """

    params: object
    alignment: Alignment
    elements: tuple[ElementMesh, ...]
    terrain: ElementMesh
