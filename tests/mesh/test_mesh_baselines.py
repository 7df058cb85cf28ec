import pytest

from bridgetwin.evaluate.mesh import evaluate_mesh
from bridgetwin.mesh.objects import mesh_instance

pytest.importorskip("open3d")


@pytest.mark.parametrize("method", ["alpha", "bpa", "poisson"])
def test_each_baseline_gives_a_surface_close_to_the_points(method, noisy_box):
    _, points = noisy_box
    result = mesh_instance(points[::4], "pier", 1, method)
    assert result.ok and result.method == method and len(result.mesh.faces) > 100
    metrics = evaluate_mesh(result.mesh, points[::20])
    assert metrics.mean_deviation < 0.03
