"""The frame an element is partitioned in: station/offset/height along the bridge axis for
elements that follow it (a curved girder stays curved), principal axes for the others."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bridgetwin.axis.frame import AxisFrame


@dataclass(frozen=True, eq=False)
class ElementFrame:
    """Maps project coordinates to the element's own (along, cross 1, cross 2) coordinates.

    kind : "axis" (station, offset, height of the bridge axis) or "pca" (principal axes,
        longest first, centred on the element's centroid)
    centre : (3,) float64, metres, project CRS; the local origin of the element
    rotation : (3, 3) float64, rows are the principal axes ("pca" only)
    axis : the bridge axis frame ("axis" only)
    """

    kind: str
    centre: np.ndarray
    rotation: np.ndarray | None = None
    axis: AxisFrame | None = None

    def to_local(self, xyz: np.ndarray) -> np.ndarray:
        """(N, 3) float64 (along, cross 1, cross 2) of points ``xyz`` (N, 3), metres."""
        xyz = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
        if self.kind == "axis":
            return self.axis.to_sth(xyz)
        return np.einsum("ij,nj->ni", self.rotation, xyz - self.centre)

    def from_local(self, local: np.ndarray) -> np.ndarray:
        """(N, 3) float64 project coordinates, metres, of element-frame points ``local``."""
        local = np.asarray(local, dtype=np.float64).reshape(-1, 3)
        if self.kind == "axis":
            return self.axis.from_sth(local)
        return np.einsum("ji,nj->ni", self.rotation, local) + self.centre


def pca_frame(xyz: np.ndarray) -> ElementFrame:
    """Principal-axes frame of ``xyz`` (N, 3): first axis the longest extent."""
    centre = xyz.mean(axis=0)
    d = xyz - centre
    covariance = np.einsum("ni,nj->ij", d, d) / max(len(xyz), 1)
    _, vectors = np.linalg.eigh(covariance)
    rotation = vectors[:, ::-1].T.copy()
    if np.linalg.det(rotation) < 0:
        rotation[2] *= -1
    return ElementFrame("pca", centre, rotation=rotation)


def axis_element_frame(xyz: np.ndarray, axis: AxisFrame) -> ElementFrame:
    """Station/offset/height frame of ``axis`` for an element with points ``xyz``."""
    return ElementFrame("axis", xyz.mean(axis=0), axis=axis)


def element_frame(xyz: np.ndarray, class_name: str, axis: AxisFrame | None, axis_classes) -> ElementFrame:
    """The axis frame for classes in ``axis_classes`` when an axis is known, else PCA."""
    if axis is not None and class_name in axis_classes:
        return axis_element_frame(xyz, axis)
    return pca_frame(xyz)
