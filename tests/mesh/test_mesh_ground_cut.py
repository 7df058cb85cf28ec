"""Elements standing in the ground end at the ground surface the terrain points show."""

import numpy as np
import trimesh

from bridgetwin.core.types import ElementMesh, PointCloud
from bridgetwin.mesh.config import GroundConfig, MeshConfig, PartitionConfig
from bridgetwin.mesh.geometry import is_watertight, mesh_volume
from bridgetwin.mesh.objects import mesh_cloud, mesh_instance
from bridgetwin.mesh.terrain import cut_at_ground

from mesh_shapes import scan_points

ONE_CELL = MeshConfig(partition=PartitionConfig(cells=(1, 1, 1)))


def _element(x=(0.0, 2.0), y=(0.0, 1.0), z=(-2.0, 6.0)) -> ElementMesh:
    box = trimesh.creation.box(bounds=np.array([[x[0], y[0], z[0]], [x[1], y[1], z[1]]]))
    return ElementMesh(np.asarray(box.vertices), np.asarray(box.faces), "pier", 1)


def _terrain(height, rng, spread=6.0, hole=None, count=4000) -> np.ndarray:
    """Terrain points around the element at ``height(x, y)``, none inside ``hole``."""
    xy = rng.uniform(-spread, spread, (count, 2)) + (1.0, 0.5)
    if hole is not None:
        (x0, y0), (x1, y1) = hole
        xy = xy[~((xy[:, 0] > x0) & (xy[:, 0] < x1) & (xy[:, 1] > y0) & (xy[:, 1] < y1))]
    return np.column_stack([xy, height(xy[:, 0], xy[:, 1]) + rng.normal(0, 0.005, len(xy))])


def test_an_element_is_cut_at_a_sloping_ground_it_hides():
    rng = np.random.default_rng(0)
    element = _element()
    slope = lambda x, y: 0.1 * x  # noqa: E731 - the ground rises 0.2 m over the element
    ground = _terrain(slope, rng, hole=((0.0, 0.0), (2.0, 1.0)))  # nothing seen under the element
    cut = cut_at_ground(element, ground, cell=0.5, margin=2.0, max_removed=0.5)
    assert cut is not None and cut.refused is None and is_watertight(cut.mesh)
    above = 2.0 * 1.0 * (6.0 - 0.1)  # the mean ground height under it is 0.1
    assert abs(mesh_volume(cut.mesh) - above) / above < 0.01
    assert abs(cut.removed - 2.0 * 1.0 * 2.1 / 16.0) < 0.01  # 2.1 m of its 8 m below the ground
    assert cut.mesh.vertices[:, 2].min() > -0.05  # the buried foot is gone


def test_a_cut_taking_most_of_the_element_is_refused_and_the_solid_kept():
    rng = np.random.default_rng(1)
    element = _element()
    high = _terrain(lambda x, y: np.full_like(x, 5.0), rng)  # "terrain" at the element's top
    cut = cut_at_ground(element, high, cell=0.5, margin=2.0, max_removed=0.5)
    assert cut.refused is not None and cut.removed > 0.8 and "of the volume" in cut.refused
    assert cut.mesh is element


def test_no_cut_without_ground_seen_near_the_element():
    far = _terrain(lambda x, y: np.zeros_like(x), np.random.default_rng(2)) + (50.0, 0.0, 0.0)
    assert cut_at_ground(_element(), far, cell=0.5, margin=2.0, max_removed=0.5) is None


def _pier_and_slab_cloud(rng):
    """A pier (from z = -2, its foot buried) and an approach slab lying on the fill, both
    scanned above the ground at z = 0 only, and the terrain around them."""
    pier = trimesh.creation.box(bounds=np.array([[0.0, 0.0, -2.0], [2.0, 1.0, 6.0]]))
    slab = trimesh.creation.box(bounds=np.array([[10.0, -2.0, 0.0], [14.0, 3.0, 0.3]]))
    above = lambda normals, points: points[:, 2] > 0.01  # noqa: E731
    pier_xyz = scan_points(pier, 6000, 0.003, rng, keep=above)
    slab_xyz = scan_points(slab, 6000, 0.003, rng, keep=lambda n, p: n[:, 2] > 0.5)  # its top only
    xy = rng.uniform((-4.0, -4.0), (18.0, 6.0), (8000, 2))
    under = ((xy[:, 0] > 0) & (xy[:, 0] < 2) & (xy[:, 1] > 0) & (xy[:, 1] < 1)) | (
        (xy[:, 0] > 10) & (xy[:, 0] < 14) & (xy[:, 1] > -2) & (xy[:, 1] < 3))
    ground_xyz = np.column_stack([xy[~under], np.zeros((~under).sum())])
    xyz = np.vstack([pier_xyz, slab_xyz, ground_xyz])
    label = np.concatenate([np.full(len(pier_xyz), 1), np.full(len(slab_xyz), 2), np.full(len(ground_xyz), 3)])
    instance = np.concatenate([np.ones(len(pier_xyz)), np.ones(len(slab_xyz)), np.zeros(len(ground_xyz))])
    return PointCloud(xyz, label=label.astype(np.uint8), instance=instance.astype(np.int32),
                      classes={0: "unlabeled", 1: "pier", 2: "approach_slab", 3: "ground"})


def test_the_stage_cuts_what_stands_in_the_ground_and_not_what_lies_on_it():
    cloud = _pier_and_slab_cloud(np.random.default_rng(3))
    results = {r.name: r for r in mesh_cloud(cloud, "partition", config=ONE_CELL)}
    pier = results["pier_1"]
    assert pier.params["ground"]["status"] == "cut" and is_watertight(pier.mesh)
    assert abs(mesh_volume(pier.mesh) - 12.0) / 12.0 < 0.03  # 2 x 1 x 6 above the ground
    assert "ground" not in results["approach_slab_1"].params  # a slab on the fill is not cut


def test_the_cut_can_be_switched_off():
    cloud = _pier_and_slab_cloud(np.random.default_rng(3))
    off = MeshConfig(partition=PartitionConfig(cells=(1, 1, 1)), ground=GroundConfig(ground_cut=False))
    pier = {r.name: r for r in mesh_cloud(cloud, "partition", config=off)}["pier_1"]
    assert "ground" not in pier.params


def test_a_refused_cut_is_a_warning_of_the_element():
    rng = np.random.default_rng(4)
    xyz = scan_points(trimesh.creation.box(bounds=np.array([[0.0, 0.0, 0.0], [2.0, 1.0, 6.0]])), 6000, 0.003, rng)
    high = _terrain(lambda x, y: np.full_like(x, 5.5), rng)
    result = mesh_instance(xyz, "pier", 1, "partition", config=ONE_CELL, ground=high)
    assert result.ok and result.params["ground"]["status"] == "refused"
    assert any("pier_1: not cut at the ground surface" in w for w in result.warnings)
    assert abs(mesh_volume(result.mesh) - 12.0) / 12.0 < 0.03


def test_the_model_says_the_element_ends_at_the_ground(tmp_path):
    import ifcopenshell.util.element as element_util

    from bridgetwin.mesh.folder import write_results
    from bridgetwin.model.config import ModelSettings
    from bridgetwin.model.inputs import read_mesh_folder
    from bridgetwin.model.objects import build_model
    from bridgetwin.model.ontology import load_ontology

    cloud = _pier_and_slab_cloud(np.random.default_rng(3))
    write_results(mesh_cloud(cloud, "partition", config=ONE_CELL), tmp_path)
    meshes, records = read_mesh_folder(tmp_path)
    assert records[("pier", 1)].ground_cut.startswith("cut at the ground surface (")
    assert records[("approach_slab", 1)].ground_cut is None
    model = build_model(meshes, load_ontology(), ModelSettings(project_name="ground"), records)
    (pier,) = [e for e in model.by_type("IfcColumn") if e.Tag == "pier_1"]
    provenance = element_util.get_psets(pier)["BridgeTwin_Provenance"]
    assert provenance["GroundCut"] == records[("pier", 1)].ground_cut


def test_a_large_element_gets_a_coarser_ground_grid_not_millions_of_cells():
    from bridgetwin.mesh.terrain import MAX_GROUND_CELLS

    rng = np.random.default_rng(5)
    # 1.5 km by 400 m, as an instance with stray points far off makes its plan box: 2.4
    # million cells of 0.5 m
    large = _element(x=(0.0, 1500.0), y=(0.0, 400.0))
    ground = np.column_stack([rng.uniform(-2, 1502, 20000), rng.uniform(-2, 402, 20000), np.zeros(20000)])
    cut = cut_at_ground(large, ground, cell=0.5, margin=2.0, max_removed=0.5)
    assert cut.refused is None and abs(cut.removed - 0.25) < 0.01  # 2 m of its 8 m below z = 0
    assert (1504 / cut.cell) * (404 / cut.cell) <= MAX_GROUND_CELLS * 1.01
