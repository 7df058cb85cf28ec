"""Voxel subsampling that keeps real points: per voxel, the point nearest its centre."""

from __future__ import annotations

import numpy as np

from bridgetwin.core.errors import ParameterError
from bridgetwin.core.types import PointCloud

_KEY_BITS = 62  # a combined voxel key must fit in int64


def voxel_keys(xyz: np.ndarray, spacing: float) -> np.ndarray:
    """(N, 3) int64 voxel indices: voxel ``i`` covers ``[i*spacing, (i+1)*spacing)``.

    xyz : (N, 3) float64, metres, project CRS. The grid is anchored at the CRS origin.
    """
    if not spacing > 0:
        raise ParameterError(f"spacing: must be > 0 metres, got {spacing!r}")
    return np.floor(np.asarray(xyz, dtype=np.float64) / spacing).astype(np.int64)


def centre_distance2(xyz: np.ndarray, keys: np.ndarray, spacing: float) -> np.ndarray:
    """(N,) float64 squared distance of each point to its voxel centre, metres^2."""
    d = xyz - (keys + 0.5) * spacing
    return np.einsum("ij,ij->i", d, d)


def voxel_subsample_index(xyz: np.ndarray, spacing: float) -> np.ndarray:
    """(M,) int64 indices of the kept points, increasing: in every occupied voxel the
    point nearest the voxel centre (ties go to the earlier point).

    xyz : (N, 3) float64, metres, project CRS; spacing : voxel edge, metres
    """
    xyz = np.asarray(xyz, dtype=np.float64)
    if len(xyz) == 0:
        return np.zeros(0, dtype=np.int64)
    keys = voxel_keys(xyz, spacing)
    d2 = centre_distance2(xyz, keys, spacing)
    key = _combined_key(keys)
    if key is None:  # grid too large for one int64 key: sort on the three indices
        order = np.lexsort((d2, keys[:, 2], keys[:, 1], keys[:, 0]))
        sorted_keys = keys[order]
        first = np.ones(len(order), dtype=bool)
        first[1:] = (sorted_keys[1:] != sorted_keys[:-1]).any(axis=1)
    else:
        order = np.lexsort((d2, key))
        sorted_key = key[order]
        first = np.ones(len(order), dtype=bool)
        first[1:] = sorted_key[1:] != sorted_key[:-1]
    return np.sort(order[first])


def voxel_subsample(cloud: PointCloud, spacing: float) -> PointCloud:
    """One real point per occupied voxel of edge ``spacing`` (metres): the point nearest
    the voxel centre, with all its attributes (labels, colours, ...). Order is kept."""
    return cloud.subset(voxel_subsample_index(cloud.xyz, spacing))


def _combined_key(keys: np.ndarray) -> np.ndarray | None:
    """(N,) int64 single key per voxel, or None when the index ranges do not fit."""
    low = keys.min(axis=0)
    span = keys.max(axis=0) - low + 1
    if float(span[0]) * float(span[1]) * float(span[2]) >= 2.0**_KEY_BITS:
        return None
    shifted = keys - low
    return (shifted[:, 0] * span[1] + shifted[:, 1]) * span[2] + shifted[:, 2]
