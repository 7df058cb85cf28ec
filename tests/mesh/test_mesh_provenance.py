"""What the mesh stage says about completion reaches the model's inputs."""

import numpy as np

from bridgetwin.axis.frame import axis_frame
from bridgetwin.core.types import Alignment, Template
from bridgetwin.mesh.folder import read_index, write_results
from bridgetwin.mesh.objects import SweepHint, mesh_instance
from bridgetwin.model.inputs import read_mesh_folder


def test_the_surface_shares_and_the_completion_are_written_and_read_back(rng, tmp_path):
    axis = axis_frame(Alignment(np.column_stack([np.linspace(0, 10, 5), np.zeros(5), np.zeros(5)])))
    # a 1 m x 0.5 m bar seen on its top and sides, its bottom hidden
    s = rng.uniform(0, 10, 30000)
    u = rng.uniform(-1, 1, len(s))
    side = rng.integers(0, 3, len(s))
    t = np.select([side == 0, side == 1], [np.full_like(u, -0.5), np.full_like(u, 0.5)], 0.5 * u)
    h = np.select([side == 0, side == 1], [-0.25 + 0.25 * u] * 2, np.zeros_like(u))
    xyz = axis.from_sth(np.column_stack([s, t, h]))
    mask = np.zeros((12, 16), bool)
    mask[1:8, 1:13] = True  # the bar grown 1 px up and left, 2 px down and right
    template = Template(mask.astype(np.uint8) * 255, mask, "road_divider", 0.1, anchor=(-0.6, 0.1), name="bar")
    result = mesh_instance(xyz, "road_divider", 1, "sweep", axis, SweepHint(template=template))
    write_results([result], tmp_path)
    record = read_index(tmp_path)[0]
    assert record["params"]["completion"]["template"] == "bar"
    shares = record["params"]["surface"]
    assert 0 < shares["design"] < shares["points"] and shares["closed"] == 0.0
    _, records = read_mesh_folder(tmp_path)
    model = records[("road_divider", 1)]
    assert model.completion == "design (template bar)"
    assert model.surface_points == shares["points"] and model.surface_design == shares["design"]
