"""Element instances: connected components in 3D of each class's labeled points.

Components are found on a voxel grid in the axis frame (station, offset, height) with
voxels of edge ``instance_gap``, 26-connected. Instances of a class are numbered by station
(pier 1 nearest the start of the axis); a class whose components each run along most of
the bridge (guardrails, road dividers) is numbered by offset instead, left (negative
offset) first, so guardrail 1 is the left one and guardrail 2 the right one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from bridgetwin.segment.config import SegmentConfig

#: a component spanning more than this fraction of the labeled stations runs "along" the bridge
_ALONG_FRACTION = 0.5


@dataclass(frozen=True)
class InstanceInfo:
    """One instance: class, number, side ("left"/"right" for along-bridge elements, else
    ""), station range (metres) and point count."""

    class_name: str
    number: int
    side: str
    s_min: float
    s_max: float
    points: int


def _components(sth: np.ndarray, config: SegmentConfig) -> np.ndarray:
    """(M,) int32 component id (from 0) of points ``sth`` (M, 3): 26-connected voxels of
    edge ``instance_gap``, so parts closer than about one voxel join."""
    voxel = config.instance_gap
    ijk = np.floor((sth - sth.min(axis=0)) / voxel).astype(np.int64)
    while np.prod(ijk.max(axis=0) + 1) > 60_000_000:  # a very long element: coarser grid
        ijk //= 2
    shape = tuple(ijk.max(axis=0) + 1)
    grid = np.zeros(shape, dtype=bool)
    grid[ijk[:, 0], ijk[:, 1], ijk[:, 2]] = True
    labels, _ = ndimage.label(grid, structure=np.ones((3, 3, 3), bool))
    return labels[ijk[:, 0], ijk[:, 1], ijk[:, 2]].astype(np.int32) - 1


def _merge_fragments(
    sth: np.ndarray, component: np.ndarray, big: np.ndarray, config: SegmentConfig
) -> tuple[np.ndarray, np.ndarray]:
    """Join fragments of one element: components (ids ``big``) whose mean offset and
    height differ by at most ``instance_merge_reach`` and whose station ranges are at
    most ``instance_merge_gap`` apart (a drain pipe interrupted where the scan missed it,
    a bearing cut by a slice). Piers along the bridge stay apart (their gap is a span);
    the two bearings of a pier stay apart (their offsets differ). Returns the relabeled
    (M,) component ids and the ids of the big components left."""
    if len(big) < 2:
        return component, big
    s_min = np.asarray(ndimage.minimum(sth[:, 0], component, big))
    s_max = np.asarray(ndimage.maximum(sth[:, 0], component, big))
    t_mean = np.asarray(ndimage.mean(sth[:, 1], component, big))
    h_mean = np.asarray(ndimage.mean(sth[:, 2], component, big))
    parent = np.arange(len(big))

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    gap = np.maximum(s_min[None, :] - s_max[:, None], s_min[:, None] - s_max[None, :])
    close = (
        (gap <= config.instance_merge_gap)
        & (np.abs(t_mean[:, None] - t_mean[None, :]) <= config.instance_merge_reach)
        & (np.abs(h_mean[:, None] - h_mean[None, :]) <= config.instance_merge_reach)
    )
    for i, j in zip(*np.nonzero(np.triu(close, 1))):
        parent[root(int(i))] = root(int(j))
    roots = np.array([root(i) for i in range(len(big))])
    target = np.arange(int(component.max()) + 1)
    target[big] = big[roots]
    return target[component], np.unique(big[roots])


def number_instances(
    sth: np.ndarray, label: np.ndarray, classes: dict[int, str], config: SegmentConfig,
    small: np.ndarray | None = None,
) -> tuple[np.ndarray, list[InstanceInfo]]:
    """(N,) int32 instance number within its class (0 = none) and the instance list.

    sth : (N, 3) float64 station, offset, height, metres; label : (N,) uint8 class ids;
    small : (256,) bool over class ids, the small elements (bearings), or None.
    Components of fewer than ``min_instance_points`` points (``min_small_instance_points``
    for a small element: a bearing on a tall pier is seen by a few dozen) get instance 0.
    """
    instance = np.zeros(len(label), dtype=np.int32)
    infos: list[InstanceInfo] = []
    labeled = label[label > 0]
    if len(labeled) == 0:
        return instance, infos
    span_all = np.ptp(sth[label > 0, 0]) if (label > 0).any() else 0.0
    for class_id in np.unique(labeled):
        members = np.flatnonzero(label == class_id)
        component = _components(sth[members], config)
        counts = np.bincount(component)
        is_small = small is not None and bool(small[class_id])
        big = np.flatnonzero(counts >= (config.min_small_instance_points if is_small else config.min_instance_points))
        if len(big) == 0:
            continue
        component, big = _merge_fragments(sth[members], component, big, config)
        counts = np.bincount(component)
        s_min = ndimage.minimum(sth[members, 0], component, big)
        s_max = ndimage.maximum(sth[members, 0], component, big)
        s_mean = ndimage.mean(sth[members, 0], component, big)
        t_mean = ndimage.mean(sth[members, 1], component, big)
        along = np.all((np.asarray(s_max) - np.asarray(s_min)) > _ALONG_FRACTION * span_all)
        order = np.argsort(t_mean if along else s_mean, kind="stable")
        number_of = np.zeros(len(counts), dtype=np.int32)
        name = classes.get(int(class_id), f"class_{int(class_id)}")
        for rank, k in enumerate(order, start=1):
            comp = big[k]
            number_of[comp] = rank
            side = ("left" if t_mean[k] < 0 else "right") if along else ""
            infos.append(
                InstanceInfo(name, rank, side, float(s_min[k]), float(s_max[k]), int(counts[comp]))
            )
        instance[members] = number_of[component]
    return instance, infos
