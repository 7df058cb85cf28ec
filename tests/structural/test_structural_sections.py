"""Section properties cut from meshes, against hand formulas."""

import numpy as np
import pytest
import trimesh
from shapely.geometry import box

from bridgetwin.core.errors import StructuralError
from bridgetwin.structural.sections import cut_polygons, section_properties

X, Y, Z = np.eye(3)


def test_a_rectangle_has_the_textbook_properties():
    b, h = 0.8, 2.0
    props = section_properties([(box(-b / 2, -h / 2, b / 2, h / 2), None)], mesh_elements=150)
    assert props.area == pytest.approx(b * h, rel=1e-9)
    assert props.iy == pytest.approx(b * h**3 / 12, rel=1e-9)
    assert props.iz == pytest.approx(h * b**3 / 12, rel=1e-9)
    # St Venant torsion of a rectangle h/b = 2.5: J = 0.249 h b^3 (Roark, beta for 2.5)
    assert props.j == pytest.approx(0.249 * h * b**3, rel=0.02)
    assert props.centroid == pytest.approx((0.0, 0.0), abs=1e-9)


def test_a_hollow_box_cut_from_a_mesh_matches_the_hand_formulas():
    width, depth, wall = 2.0, 1.0, 0.1
    outer = trimesh.creation.box([10, width, depth])
    inner = trimesh.creation.box([12, width - 2 * wall, depth - 2 * wall])
    tube = outer.difference(inner)
    polygon = cut_polygons(tube.vertices, tube.faces, np.zeros(3), X, Y, Z, "tube at x = 0")
    props = section_properties([(polygon, None)], mesh_elements=400)
    bi, hi = width - 2 * wall, depth - 2 * wall
    assert props.area == pytest.approx(width * depth - bi * hi, rel=1e-6)
    assert props.iy == pytest.approx((width * depth**3 - bi * hi**3) / 12, rel=1e-6)
    assert props.iz == pytest.approx((depth * width**3 - hi * bi**3) / 12, rel=1e-6)
    # Bredt: J = 4 Am^2 / sum(s / t) on the wall mid-lines (thin walls: within 5 %)
    am = (width - wall) * (depth - wall)
    bredt = 4 * am**2 / (2 * ((width - wall) + (depth - wall)) / wall)
    assert props.j == pytest.approx(bredt, rel=0.05)


def test_a_section_of_two_materials_is_transformed_to_the_larger_one():
    concrete, steel = (3.0e10, 0.2), (2.1e11, 0.3)
    deck = box(-1, 0, 1, 0.5)
    plate = box(-0.5, -0.02, 0.5, 0.0)
    props = section_properties([(deck, concrete), (plate, steel)], torsion=False)
    assert props.area == pytest.approx(1.0 + 0.02 * 7.0, rel=1e-6)


def test_an_open_mesh_is_refused_naming_the_element():
    tube = trimesh.creation.box([10, 2, 1])
    keep = [k for k, normal in enumerate(tube.face_normals) if not np.allclose(normal, [0, 0, 1])]
    with pytest.raises(StructuralError, match="girder_1 at station 3.00 m.*not closed"):
        cut_polygons(tube.vertices, tube.faces[keep], np.zeros(3), X, Y, Z, "girder_1 at station 3.00 m")


def test_a_girder_overlapping_the_slab_by_a_sliver_is_meshed_once():
    slab = box(-3, -0.25, 3, 0.0)
    girder = box(-0.2, -1.5, 0.2, -0.25 + 1e-5)  # its top a hundredth of a millimetre into the slab
    props = section_properties([(slab, (3.2e10, 0.2)), (girder, (3.6e10, 0.2))], torsion=False)
    assert props.area == pytest.approx(6 * 0.25 + 0.4 * 1.25 * 3.6 / 3.2, rel=1e-3)
