import numpy as np
import trimesh

from bridgetwin.core import ElementMesh
from bridgetwin.mesh.geometry import convex_hull_mesh, is_watertight, shell_is_closed


def two_boxes_touching_along_an_edge() -> ElementMesh:
    a = trimesh.creation.box((1, 1, 1))
    b = trimesh.creation.box((1, 1, 1))
    b.apply_translation((1, 1, 0))  # shares the vertical edge x = y = 0.5 with a
    both = trimesh.util.concatenate([a, b])
    return ElementMesh(both.vertices + [2.6e6, 1.2e6, 400], both.faces, "bearing", 1)


def test_a_pinched_union_is_not_a_closed_shell_although_each_edge_has_two_faces():
    mesh = two_boxes_touching_along_an_edge()
    assert mesh.to_trimesh().is_watertight
    assert not shell_is_closed(mesh.vertices, mesh.faces)
    assert not is_watertight(mesh)


def test_the_convex_hull_fallback_is_closed_outward_and_encloses_the_parts():
    hull = convex_hull_mesh(two_boxes_touching_along_an_edge())
    assert is_watertight(hull)
    assert hull.to_trimesh().volume > 2.0 - 1e-9
    assert hull.class_name == "bearing" and np.isfinite(hull.vertices).all()
