"""Baseline surface reconstructions on the same points (Open3D): alpha shape, ball
pivoting and screened Poisson. They often give open or non-manifold meshes when faces are
missing from the scan; the evaluation reports it.

Open3D is an optional extra: ``pip install 'bridgetwin[open3d]'``.
"""

from __future__ import annotations

import numpy as np

from bridgetwin.core.errors import MeshError
from bridgetwin.core.types import ElementMesh
from bridgetwin.mesh.config import MeshConfig
from bridgetwin.mesh.robust import estimate_spacing


def _open3d():
    try:
        import open3d
    except ImportError:
        raise MeshError(
            "baselines need Open3D; install it with: pip install 'bridgetwin[open3d]'"
        ) from None
    return open3d


def _cloud(xyz: np.ndarray, config: MeshConfig, normals: bool):
    o3d = _open3d()
    if len(xyz) > config.baseline.baseline_max_points:
        rng = np.random.default_rng(0)
        xyz = xyz[rng.choice(len(xyz), config.baseline.baseline_max_points, replace=False)]
    spacing = estimate_spacing(xyz, config.clean.spacing_sample)
    centre = xyz.mean(axis=0)
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(xyz - centre))
    if normals:
        cloud.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=4 * spacing, max_nn=30))
        cloud.orient_normals_towards_camera_location(np.zeros(3))
        # the centre lies inside a solid element: flip normals to point outward
        cloud.normals = o3d.utility.Vector3dVector(-np.asarray(cloud.normals))
    return cloud, centre, spacing


def _element(mesh, centre, class_name: str, instance: int) -> ElementMesh:
    mesh.remove_duplicated_vertices()
    mesh.remove_degenerate_triangles()
    mesh.remove_unreferenced_vertices()
    faces = np.asarray(mesh.triangles, dtype=np.int64)
    if len(faces) == 0:
        raise MeshError(f"{class_name}_{instance}: the reconstruction produced no triangles")
    return ElementMesh(np.asarray(mesh.vertices) + centre, faces, class_name, instance)


def alpha_shape_mesh(xyz: np.ndarray, class_name: str, instance: int, config: MeshConfig = MeshConfig()) -> ElementMesh:
    """Open3D alpha shape with alpha = ``alpha_spacings`` point spacings."""
    o3d = _open3d()
    cloud, centre, spacing = _cloud(xyz, config, normals=False)
    mesh = o3d.geometry.TriangleMesh.create_from_point_cloud_alpha_shape(cloud, config.baseline.alpha_spacings * spacing)
    return _element(mesh, centre, class_name, instance)


def ball_pivoting_mesh(xyz: np.ndarray, class_name: str, instance: int, config: MeshConfig = MeshConfig()) -> ElementMesh:
    """Open3D ball pivoting with radii ``bpa_radii_spacings`` point spacings (normals first)."""
    o3d = _open3d()
    cloud, centre, spacing = _cloud(xyz, config, normals=True)
    radii = o3d.utility.DoubleVector([r * spacing for r in config.baseline.bpa_radii_spacings])
    mesh = o3d.geometry.TriangleMesh.create_from_point_cloud_ball_pivoting(cloud, radii)
    return _element(mesh, centre, class_name, instance)


def poisson_mesh(xyz: np.ndarray, class_name: str, instance: int, config: MeshConfig = MeshConfig()) -> ElementMesh:
    """Open3D screened Poisson at ``poisson_depth``; low-density vertices trimmed."""
    o3d = _open3d()
    cloud, centre, _ = _cloud(xyz, config, normals=True)
    mesh, density = o3d.geometry.TriangleMesh.create_from_point_cloud_poisson(cloud, depth=config.baseline.poisson_depth)
    density = np.asarray(density)
    if len(density):
        mesh.remove_vertices_by_mask(density < np.quantile(density, config.baseline.poisson_density_quantile))
    return _element(mesh, centre, class_name, instance)
