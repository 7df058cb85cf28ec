"""Small closed element meshes of a bridge at Swiss LV95 coordinates, and its axis: shared
by the model tests (a module of its own, since ``conftest`` is no importable name when
tests run in parallel)."""

from __future__ import annotations

import numpy as np

from bridgetwin.core.types import ElementMesh

EAST, NORTH, HEIGHT = 2_600_123.4, 1_200_456.7, 451.2


def _placed(tm, class_name: str, instance: int, offset) -> ElementMesh:
    tm = tm.copy()
    tm.apply_translation([EAST + offset[0], NORTH + offset[1], HEIGHT + offset[2]])
    return ElementMesh(np.asarray(tm.vertices), np.asarray(tm.faces), class_name, instance)


def bridge_meshes(jitter: float = 0.0, seed: int = 7) -> list[ElementMesh]:
    """One or two closed meshes of every class of the synthetic bridge; ``jitter`` moves
    each element by a seeded random offset (metres) so volumes stay exact."""
    import trimesh

    rng = np.random.default_rng(seed)
    turn = trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0])
    shapes = [
        (trimesh.creation.cylinder(radius=1.0, height=20.0, sections=32), "pier", 1, (0, 0, 0)),
        (trimesh.creation.cylinder(radius=1.0, height=20.0, sections=32), "pier", 2, (40, 0, 0)),
        (trimesh.creation.box([60.0, 6.0, 3.0]), "box_girder", 1, (20, 0, 12)),
        (trimesh.creation.box([0.8, 0.8, 0.3]), "bearing", 1, (0, 0, 10.2)),
        (trimesh.creation.box([0.8, 0.8, 0.3]), "bearing", 2, (40, 0, 10.2)),
        (trimesh.creation.box([4.0, 8.0, 6.0]), "abutment", 1, (-12, 0, 8)),
        (trimesh.creation.box([60.0, 0.3, 0.8]), "guardrail", 1, (20, 2.8, 14)),
        (trimesh.creation.box([60.0, 0.5, 1.0]), "road_divider", 1, (20, 0, 14)),
        (trimesh.creation.box([60.0, 5.0, 0.1]), "pavement", 1, (20, 0, 13.55)),
        (trimesh.creation.cylinder(radius=0.1, height=60.0, sections=16, transform=turn), "drain_pipe", 1, (20, -2, 11)),
    ]
    meshes = []
    for tm, name, instance, offset in shapes:
        shift = np.asarray(offset, dtype=float) + rng.uniform(-jitter, jitter, 3)
        meshes.append(_placed(tm, name, instance, shift))
    return meshes


def bridge_axis(radius: float = 800.0, grade: float = 0.02, start: float = -20.0, end: float = 70.0, step: float = 2.0):
    """The small bridge's axis: an arc of ``radius`` metres in plan (turning left) along
    +x through the piers, rising at ``grade``, 14 m above the meshes' base, as a polyline
    every ``step`` metres from station ``start`` to ``end`` (relative to the first pier)."""
    from bridgetwin.core.types import Alignment

    s = np.arange(start, end + step / 2, step)
    angle = (s - start) / radius
    x = start + radius * np.sin(angle)
    y = radius * (1.0 - np.cos(angle)) - radius * (1.0 - np.cos((20.0 - start) / radius))
    return Alignment(np.column_stack([EAST + x, NORTH + y, HEIGHT + 14.0 + grade * (s - start)]))
