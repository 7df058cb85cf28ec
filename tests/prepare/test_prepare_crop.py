import json

import numpy as np
import pytest
import shapely

from bridgetwin.core.errors import InputFileError, ParameterError
from bridgetwin.prepare import crop_box, crop_polygon, polygon_mask, read_polygon

L_SHAPE = [(0, 0), (4, 0), (4, 1), (1, 1), (1, 3), (0, 3)]


def test_crop_box_keeps_exactly_the_points_inside_the_box_faces_included(bridge_cloud):
    lower, upper = np.array([-2.0, -1.0, 0.5]), np.array([2.5, 1.0, 4.0])
    out = crop_box(bridge_cloud, lower, upper)
    xyz = bridge_cloud.xyz
    truth = (
        (xyz[:, 0] >= -2) & (xyz[:, 0] <= 2.5) & (xyz[:, 1] >= -1) & (xyz[:, 1] <= 1)
        & (xyz[:, 2] >= 0.5) & (xyz[:, 2] <= 4)
    )
    assert 0 < len(out) < len(bridge_cloud)
    assert np.array_equal(out.xyz, xyz[truth])
    assert np.array_equal(out.label, bridge_cloud.label[truth])
    assert np.array_equal(out.rgb, bridge_cloud.rgb[truth])
    on_face = crop_box(bridge_cloud.subset(np.arange(3)), bridge_cloud.xyz[0], bridge_cloud.xyz[0])
    assert len(on_face) >= 1


def test_crop_polygon_matches_shapely_for_an_l_shaped_plan(rng):
    from bridgetwin.core.types import PointCloud

    xyz = rng.uniform(-0.5, 4.5, (20000, 3))
    cloud = PointCloud(xyz, label=rng.integers(0, 9, len(xyz)).astype(np.uint8))
    out = crop_polygon(cloud, L_SHAPE)
    truth = shapely.contains_xy(shapely.Polygon(L_SHAPE), xyz[:, 0], xyz[:, 1])
    assert np.array_equal(out.xyz, xyz[truth])
    assert np.array_equal(out.label, cloud.label[truth])
    clockwise = crop_polygon(cloud, L_SHAPE[::-1])
    assert np.array_equal(clockwise.xyz, out.xyz)


def test_points_on_the_polygon_boundary_are_kept():
    xyz = np.array([[2.0, 0.0, 5.0], [0.0, 2.0, 0.0], [1.0, 2.0, 0.0], [2.0, 2.0, 0.0]])
    assert polygon_mask(xyz, L_SHAPE).tolist() == [True, True, True, False]


def test_a_polygon_with_fewer_than_three_vertices_is_a_parameter_error():
    with pytest.raises(ParameterError, match="crop_polygon"):
        polygon_mask(np.zeros((2, 3)), [(0, 0), (1, 1)])


def test_polygons_are_read_from_csv_and_geojson(tmp_path):
    csv = tmp_path / "plan.csv"
    csv.write_text("x,y\n" + "\n".join(f"{x},{y}" for x, y in L_SHAPE) + "\n")
    geo = tmp_path / "plan.geojson"
    ring = [list(p) for p in L_SHAPE] + [list(L_SHAPE[0])]
    geo.write_text(json.dumps({"type": "Feature", "geometry": {"type": "Polygon", "coordinates": [ring]}}))
    assert read_polygon(csv) == tuple(map(tuple, np.asarray(L_SHAPE, float).tolist()))
    assert read_polygon(geo)[:6] == read_polygon(csv)


def test_a_polygon_file_that_is_not_a_polygon_names_the_file(tmp_path):
    bad = tmp_path / "plan.csv"
    bad.write_text("x,y\n1,2\n3,4\n")
    with pytest.raises(InputFileError, match="plan.csv"):
        read_polygon(bad)
