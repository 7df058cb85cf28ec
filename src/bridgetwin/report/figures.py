"""Figures for the report, drawn with matplotlib (Agg) to PNG bytes."""

from __future__ import annotations

import io

import numpy as np


def _png(figure) -> bytes:
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=110, bbox_inches="tight")
    import matplotlib.pyplot as plt

    plt.close(figure)
    return buffer.getvalue()


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plan_figure(xyz: np.ndarray, axis_points: np.ndarray, origin: np.ndarray, max_points: int = 60_000) -> bytes:
    """Plan view of the cloud (a random sample, grey) with the bridge axis (red).

    xyz : (N, 3) float64, project CRS; axis_points : (M, 3); origin : (3,) subtracted for display
    """
    plt = _pyplot()
    rng = np.random.default_rng(0)
    sample = xyz[rng.choice(len(xyz), min(len(xyz), max_points), replace=False)] - origin
    axis = axis_points - origin
    figure, ax = plt.subplots(figsize=(7, 4))
    ax.scatter(sample[:, 0], sample[:, 1], s=0.2, c="0.6", linewidths=0)
    ax.plot(axis[:, 0], axis[:, 1], "r-", lw=1.5, label="axis")
    ax.plot(*axis[0, :2], "ro")
    ax.set_aspect("equal")
    ax.set_xlabel(f"E - {origin[0]:.0f} [m]")
    ax.set_ylabel(f"N - {origin[1]:.0f} [m]")
    ax.legend(loc="best")
    return _png(figure)


def deviation_figure(sth: np.ndarray, distance: np.ndarray, limit: float = 0.05, max_points: int = 80_000) -> bytes:
    """Unrolled elevation (station vs height) coloured by point-to-mesh distance.

    sth : (N, 3) station/offset/height, metres; distance : (N,) metres
    """
    plt = _pyplot()
    rng = np.random.default_rng(0)
    pick = rng.choice(len(sth), min(len(sth), max_points), replace=False)
    figure, ax = plt.subplots(figsize=(9, 3.5))
    art = ax.scatter(sth[pick, 0], sth[pick, 2], c=distance[pick], s=0.4, cmap="turbo", vmin=0, vmax=limit, linewidths=0)
    figure.colorbar(art, ax=ax, label="distance to mesh [m]")
    ax.set_xlabel("station [m]")
    ax.set_ylabel("height above axis [m]")
    return _png(figure)


def timing_figure(steps: list[tuple[str, float]]) -> bytes:
    """Horizontal bars of seconds per step."""
    plt = _pyplot()
    figure, ax = plt.subplots(figsize=(6, 0.4 * len(steps) + 1))
    names = [s for s, _ in steps][::-1]
    seconds = [t for _, t in steps][::-1]
    ax.barh(names, seconds, color="#4a7ab5")
    ax.set_xlabel("seconds")
    return _png(figure)
