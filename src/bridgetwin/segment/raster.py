"""Flatten points of a slice to an 8-bit occupancy image (the section image convention of
DESIGN.md: columns are offset t, rows are height h, row 0 highest, one pixel = one voxel)."""

from __future__ import annotations

import numpy as np


def occupancy_image(
    t: np.ndarray,
    h: np.ndarray,
    pixel_size: float,
    t0: float,
    h0: float,
    shape: tuple[int, int],
) -> np.ndarray:
    """(H, W) uint8 image, 255 where at least one point falls in the pixel, else 0.

    t, h : (N,) float64, metres, in the axis frame; points outside the image are ignored.
    """
    return np.where(point_counts(t, h, pixel_size, t0, h0, shape) > 0, 255, 0).astype(np.uint8)


def point_counts(
    t: np.ndarray,
    h: np.ndarray,
    pixel_size: float,
    t0: float,
    h0: float,
    shape: tuple[int, int],
) -> np.ndarray:
    """(H, W) int64 number of points in each pixel: row 0 at height ``h0``, column 0 at
    offset ``t0``, pixels of ``pixel_size`` metres."""
    rows = np.floor((h0 - np.asarray(h)) / pixel_size).astype(np.int64)
    cols = np.floor((np.asarray(t) - t0) / pixel_size).astype(np.int64)
    inside = (rows >= 0) & (rows < shape[0]) & (cols >= 0) & (cols < shape[1])
    flat = rows[inside] * shape[1] + cols[inside]
    return np.bincount(flat, minlength=shape[0] * shape[1]).reshape(shape)
