"""A small two-span box-girder bridge made of closed meshes (no scan)."""

from __future__ import annotations

import numpy as np

from bridgetwin.core.types import ElementMesh

LENGTH, WIDTH, DEPTH, WALL = 40.0, 6.0, 2.0, 0.3
DECK_TOP = 10.0
BEARING_LINES = (0.5, 20.0, 39.5)


def _box(lo, hi):
    import trimesh

    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    box = trimesh.creation.box(hi - lo)
    box.apply_translation((lo + hi) / 2)
    return box


def _mesh(tm, class_name: str, instance: int, shift) -> ElementMesh:
    return ElementMesh(np.asarray(tm.vertices) + shift, np.asarray(tm.faces), class_name, instance)


def small_bridge(shift=(2_600_000.0, 1_200_000.0, 400.0), bearings: bool = True) -> list[ElementMesh]:
    """Deck 40 m (hollow box 6 x 2 m, walls 0.3 m) on bearings at 0.5, 20 and 39.5 m:
    two abutments and one pier; pavement on top. ``shift`` places it in LV95."""
    bottom = DECK_TOP - DEPTH
    outer = _box((0, -WIDTH / 2, bottom), (LENGTH, WIDTH / 2, DECK_TOP))
    inner = _box((-1, -WIDTH / 2 + WALL, bottom + WALL), (LENGTH + 1, WIDTH / 2 - WALL, DECK_TOP - WALL))
    shift = np.asarray(shift, float)
    meshes = [_mesh(outer.difference(inner), "box_girder", 1, shift)]
    meshes.append(_mesh(_box((0, -2.5, DECK_TOP), (LENGTH, 2.5, DECK_TOP + 0.08)), "pavement", 1, shift))
    meshes.append(_mesh(_box((-1.0, -4, 2), (1.5, 4, bottom - 0.2)), "abutment", 1, shift))
    meshes.append(_mesh(_box((38.5, -4, 2), (41.0, 4, bottom - 0.2)), "abutment", 2, shift))
    meshes.append(_mesh(_box((19.4, -2.5, 0), (20.6, 2.5, bottom - 0.2)), "pier", 1, shift))
    if bearings:
        n = 0
        for x in BEARING_LINES:
            for y in (-2.0, 2.0):
                n += 1
                meshes.append(_mesh(_box((x - 0.25, y - 0.25, bottom - 0.2), (x + 0.25, y + 0.25, bottom)), "bearing", n, shift))
    return meshes
