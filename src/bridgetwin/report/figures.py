"""Figures for the report, drawn with matplotlib (Agg, offline) to PNG bytes.

Every figure carries its own legend or colour bar. Element classes have one colour in
every figure of a report: :class:`ClassColours` gives it, from the order of the class
table (so no class is named here), and unlabeled points are light grey.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

#: colour of points with no class (class id 0), RGB in [0, 1]
UNLABELED_COLOUR = (0.80, 0.80, 0.80)
#: light direction of the shaded model views (unit vector, world frame; from above, front left)
LIGHT = np.array([-0.35, -0.55, 0.76])
#: the view of the 3D pictures: degrees above the horizon, degrees from the axis direction
ELEVATION_DEG = 20.0
AZIMUTH_FROM_AXIS_DEG = -55.0
#: longest triangle edge of a model picture, as a share of the bridge's length, and its floor (m)
SPLIT_EDGE = 1 / 40
MIN_SPLIT_EDGE = 2.0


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


def _sample(count: int, limit: int, seed: int = 0) -> np.ndarray:
    """Indices of a seeded random sample of at most ``limit`` of ``count`` items, sorted."""
    if count <= limit:
        return np.arange(count)
    return np.sort(np.random.default_rng(seed).choice(count, limit, replace=False))


@dataclass(frozen=True)
class ClassColours:
    """One RGB colour per class name, for every figure and legend of a report.

    >>> colours = ClassColours.from_table({0: "unlabeled", 1: "deck", 2: "pier"})
    >>> colours.of("unlabeled") == UNLABELED_COLOUR, colours.of("deck") != colours.of("pier")
    (True, True)
    """

    colours: dict[str, tuple[float, float, float]]

    @classmethod
    def from_table(cls, classes: dict[int, str]) -> ClassColours:
        """Colours for a class table (id -> name): id 0 light grey, the others in id order
        from matplotlib's qualitative palettes (tab10, then tab20b and tab20c)."""
        from matplotlib import colormaps

        palette = [tuple(c[:3]) for name in ("tab10", "tab20b", "tab20c") for c in colormaps[name].colors]
        colours: dict[str, tuple[float, float, float]] = {}
        for position, key in enumerate(k for k in sorted(classes) if k != 0):
            colours[classes[key]] = tuple(float(v) for v in palette[position % len(palette)])
        if 0 in classes:
            colours[classes[0]] = UNLABELED_COLOUR
        return cls(colours)

    def of(self, name: str) -> tuple[float, float, float]:
        return self.colours.get(name, UNLABELED_COLOUR)

    def array(self, names: Sequence[str]) -> np.ndarray:
        """(len(names), 3) float RGB."""
        return np.array([self.of(n) for n in names], dtype=float).reshape(-1, 3)

    def handles(self, names: Sequence[str]):
        """Legend patches for ``names``, in that order."""
        from matplotlib.patches import Patch

        return [Patch(facecolor=self.of(n), edgecolor="0.3", linewidth=0.5, label=n.replace("_", " ")) for n in names]


def _legend_below(figure, handles, title: str | None = None) -> None:
    columns = min(len(handles), 5) or 1
    figure.legend(handles=handles, loc="lower center", ncol=columns, frameon=False, title=title,
                  bbox_to_anchor=(0.5, -0.02), fontsize=8, title_fontsize=8)


# --- 3D views ------------------------------------------------------------------------


@dataclass(frozen=True)
class View:
    """An orthographic view of the bridge for the 3D pictures.

    origin : (3,) metres subtracted from every coordinate; elevation : degrees of the view
    direction above the horizon; azimuth : degrees of the direction to the viewer,
    counter-clockwise from east (matplotlib's ``elev`` and ``azim``).
    """

    origin: np.ndarray
    elevation: float
    azimuth: float
    length: float

    @classmethod
    def of_points(cls, xyz: np.ndarray) -> View:
        """A view of points (N, 3), metres: obliquely at the side of the bridge, from the
        left of its main plan direction (found by PCA), from above."""
        origin = np.floor(xyz.min(axis=0))
        plan = xyz[_sample(len(xyz), 20_000), :2] - origin[:2]
        plan = plan - plan.mean(axis=0)
        _, _, vt = np.linalg.svd(plan, full_matrices=False)
        along = np.degrees(np.arctan2(vt[0, 1], vt[0, 0]))
        length = float(np.ptp(plan @ vt[0]))
        return cls(origin, ELEVATION_DEG, float(along + AZIMUTH_FROM_AXIS_DEG), max(length, 1.0))

    def basis(self) -> np.ndarray:
        """(3, 3): rows right, up and towards the viewer (unit vectors, world frame)."""
        el, az = np.radians(self.elevation), np.radians(self.azimuth)
        towards = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
        right = np.array([-np.sin(az), np.cos(az), 0.0])
        return np.stack([right, np.cross(towards, right), towards])

    def project(self, xyz: np.ndarray) -> np.ndarray:
        """(..., 3) screen x, screen y and depth (larger = nearer the viewer), metres."""
        return (np.asarray(xyz) - self.origin) @ self.basis().T


def _view_axes(plt, view: View, extent: np.ndarray):
    """A figure and axes for projected coordinates ``extent`` (N, 2), equal scale."""
    span = np.ptp(extent, axis=0) if len(extent) else np.ones(2)
    height = float(np.clip(9.5 * span[1] / max(span[0], 1e-6), 1.5, 7.0))
    figure, ax = plt.subplots(figsize=(9.5, height + 1.0))
    ax.set_aspect("equal")
    ax.set_axis_off()
    if len(extent):
        pad = 0.02 * span
        ax.set_xlim(extent[:, 0].min() - pad[0], extent[:, 0].max() + pad[0])
        ax.set_ylim(extent[:, 1].min() - pad[1], extent[:, 1].max() + pad[1])
    return figure, ax


def _scale_bar(ax, length: float) -> None:
    """A scale bar of a round length (about a fifth of ``length`` metres) at the lower left."""
    from matplotlib.lines import Line2D

    raw = length / 5
    step = 10 ** np.floor(np.log10(raw))
    bar = float(min((m * step for m in (1, 2, 5, 10)), key=lambda v: abs(v - raw)))
    x0, _ = ax.get_xlim()
    y0, _ = ax.get_ylim()
    ax.add_line(Line2D([x0, x0 + bar], [y0, y0], color="0.15", lw=2.5, solid_capstyle="butt"))
    ax.text(x0 + bar / 2, y0, f"{bar:g} m", ha="center", va="bottom", fontsize=8)


def _shaded(faces_xyz: np.ndarray, colour: np.ndarray) -> np.ndarray:
    """(F, 3) RGB of triangles (F, 3, 3) of one colour, lit from :data:`LIGHT`."""
    normal = np.cross(faces_xyz[:, 1] - faces_xyz[:, 0], faces_xyz[:, 2] - faces_xyz[:, 0])
    length = np.linalg.norm(normal, axis=1, keepdims=True)
    normal = normal / np.where(length > 0, length, 1.0)
    light = LIGHT / np.linalg.norm(LIGHT)
    intensity = 0.45 + 0.55 * np.abs(normal @ light)
    return np.clip(colour[None, :] * intensity[:, None], 0.0, 1.0)


@dataclass(frozen=True)
class MeshPart:
    """One element mesh for a picture: class name, vertices (V, 3) float64 metres in the
    project CRS, faces (F, 3) int."""

    class_name: str
    vertices: np.ndarray
    faces: np.ndarray


def model_figure(parts: Sequence[MeshPart], colours: ClassColours, view: View) -> bytes:
    """The element meshes, shaded and coloured by class, seen in ``view`` (orthographic,
    drawn far to near); a scale bar and a legend of the classes shown.

    Long triangles are split first (edges of at most :data:`SPLIT_EDGE` of the bridge's
    length, and at least :data:`MIN_SPLIT_EDGE`), so that drawing far to near (by triangle
    centre) puts a face in front of the faces it hides.
    """
    import trimesh
    from matplotlib.collections import PolyCollection

    plt = _pyplot()
    polygons, depth, face_colours = [], [], []
    for part in parts:
        vertices, faces = trimesh.remesh.subdivide_to_size(part.vertices - view.origin, part.faces,
                                                           max_edge=max(SPLIT_EDGE * view.length, MIN_SPLIT_EDGE),
                                                           max_iter=12)
        triangles = vertices[faces]
        screen = view.project(triangles + view.origin)
        polygons.append(screen[..., :2])
        depth.append(screen[..., 2].mean(axis=1))
        face_colours.append(_shaded(triangles, np.asarray(colours.of(part.class_name))))
    extent = np.concatenate([p.reshape(-1, 2) for p in polygons]) if polygons else np.zeros((0, 2))
    figure, ax = _view_axes(plt, view, extent)
    if polygons:
        order = np.argsort(np.concatenate(depth), kind="stable")
        rgb = np.concatenate(face_colours)[order]
        ax.add_collection(PolyCollection(np.concatenate(polygons)[order], facecolors=rgb, edgecolors=rgb,
                                         linewidths=0.2, antialiased=True))
        _scale_bar(ax, view.length)
    names = list(dict.fromkeys(p.class_name for p in parts))
    _legend_below(figure, colours.handles(names), "element class")
    return _png(figure)


def cloud_figure(xyz: np.ndarray, names: np.ndarray, colours: ClassColours, view: View,
                 max_points: int = 200_000) -> bytes:
    """The labeled points (a seeded sample), coloured by class, seen in ``view`` (drawn far
    to near); a scale bar and a legend of the classes.

    xyz : (N, 3) float64 metres, project CRS; names : (N,) class name of each point
    """
    plt = _pyplot()
    pick = _sample(len(xyz), max_points)
    screen = view.project(xyz[pick])
    order = np.argsort(screen[:, 2], kind="stable")
    figure, ax = _view_axes(plt, view, screen[:, :2])
    ax.scatter(screen[order, 0], screen[order, 1], c=colours.array(names[pick][order]), s=0.25, linewidths=0)
    _scale_bar(ax, view.length)
    present = [n for n in colours.colours if n in set(names[pick].tolist())]
    _legend_below(figure, colours.handles(present), "class of the points")
    return _png(figure)


# --- plan, sections, deviation -------------------------------------------------------


def plan_figure(xyz: np.ndarray, axis_points: np.ndarray, origin: np.ndarray, max_points: int = 60_000,
                names: np.ndarray | None = None, colours: ClassColours | None = None) -> bytes:
    """Plan view of the cloud (a random sample; coloured by class when ``names`` and
    ``colours`` are given, else grey) with the bridge axis (red line, start dot).

    xyz : (N, 3) float64, project CRS; axis_points : (M, 3); origin : (3,) subtracted for display
    """
    from matplotlib.lines import Line2D

    plt = _pyplot()
    pick = _sample(len(xyz), max_points)
    sample = xyz[pick] - origin
    axis = axis_points - origin
    figure, ax = plt.subplots(figsize=(9, 4.2))
    handles = []
    if names is not None and colours is not None:
        ax.scatter(sample[:, 0], sample[:, 1], s=0.2, c=colours.array(names[pick]), linewidths=0)
        handles = colours.handles([n for n in colours.colours if n in set(names[pick].tolist())])
    else:
        ax.scatter(sample[:, 0], sample[:, 1], s=0.2, c="0.6", linewidths=0)
        handles = [Line2D([], [], marker="o", ls="", color="0.6", markersize=4, label="points")]
    ax.plot(axis[:, 0], axis[:, 1], "r-", lw=1.5)
    ax.plot(*axis[0, :2], "ro")
    handles += [Line2D([], [], color="r", lw=1.5, label="bridge axis"),
                Line2D([], [], color="r", marker="o", ls="", label="axis start (station 0)")]
    ax.set_aspect("equal")
    ax.set_xlabel(f"E - {origin[0]:.0f} [m]")
    ax.set_ylabel(f"N - {origin[1]:.0f} [m]")
    _legend_below(figure, handles)
    figure.subplots_adjust(bottom=0.28)
    return _png(figure)


def section_figure(mapping_rgb: np.ndarray, extent: tuple[float, float, float, float],
                   th: np.ndarray, names: np.ndarray, colours: ClassColours, max_points: int = 40_000) -> bytes:
    """One cross-section: left, what template matching saw (the section image, matched
    pixels in red); right, the points of the slice coloured by their class.

    mapping_rgb : (H, W, 3) uint8 RGB mapping image; extent : (t_left, t_right, h_bottom,
    h_top) metres of the image; th : (N, 2) offset and height of the slice's points,
    metres; names : (N,) class name of each point
    """
    from matplotlib.patches import Patch

    plt = _pyplot()
    figure, (left, right) = plt.subplots(1, 2, figsize=(10, 3.8), sharex=True, sharey=True)
    shown = mapping_rgb.copy()
    empty = shown.max(axis=2) == 0
    shown[empty] = 255  # paper white where the section holds no point
    left.imshow(shown, extent=extent, interpolation="nearest", aspect="equal")
    left.set_title("template matching (section image)", fontsize=9)
    left.legend(handles=[Patch(facecolor=(160 / 255,) * 3, label="pixel holding points"),
                         Patch(facecolor=(1, 0, 0), label="pixel matched by a template")],
                loc="lower center", bbox_to_anchor=(0.5, -0.42), ncol=1, fontsize=8, frameon=False)
    pick = _sample(len(th), max_points)
    right.scatter(th[pick, 0], th[pick, 1], s=1.0, c=colours.array(names[pick]), linewidths=0)
    right.set_title("labeled points of the slice", fontsize=9)
    right.set_aspect("equal")
    present = [n for n in colours.colours if n in set(names[pick].tolist())]
    right.legend(handles=colours.handles(present), loc="lower center", bbox_to_anchor=(0.5, -0.42),
                 ncol=min(len(present), 4) or 1, fontsize=8, frameon=False)
    for ax in (left, right):
        ax.set_xlabel("offset from the axis [m]")
    left.set_ylabel("height above the axis [m]")
    left.set_xlim(extent[0], extent[1])
    left.set_ylim(extent[2], extent[3])
    return _png(figure)


def deviation_figure(sth: np.ndarray, distance: np.ndarray, limit: float = 0.05, max_points: int = 80_000) -> bytes:
    """Unrolled elevation (station vs height) coloured by point-to-mesh distance.

    sth : (N, 3) station/offset/height, metres; distance : (N,) metres
    """
    plt = _pyplot()
    pick = _sample(len(sth), max_points)
    figure, ax = plt.subplots(figsize=(9, 3.5))
    art = ax.scatter(sth[pick, 0], sth[pick, 2], c=100 * distance[pick], s=0.4, cmap="turbo", vmin=0,
                     vmax=100 * limit, linewidths=0)
    figure.colorbar(art, ax=ax, label="distance of the point to its mesh [cm]", extend="max")
    ax.set_xlabel("station along the axis [m]")
    ax.set_ylabel("height above the axis [m]")
    return _png(figure)


# --- bars ------------------------------------------------------------------------------


def volume_figure(names: Sequence[str], whole: Sequence[float | None], above: Sequence[float | None]) -> bytes:
    """Horizontal bars of the volume error per element, percent: against the whole true
    element and against its part above the ground surface."""
    plt = _pyplot()
    count = len(names)
    figure, ax = plt.subplots(figsize=(8, 0.28 * count + 1.6))
    y = np.arange(count)[::-1]
    as_array = lambda values: np.array([np.nan if v is None else 100 * v for v in values], dtype=float)  # noqa: E731
    ax.barh(y + 0.2, as_array(whole), height=0.38, color="#4a7ab5", label="against the whole true element")
    if any(v is not None for v in above):
        ax.barh(y - 0.2, as_array(above), height=0.38, color="#e08a2c", label="against its part above the ground")
    ax.axvline(0, color="0.2", lw=0.8)
    ax.set_yticks(y, [n.replace("_", " ") for n in names], fontsize=8)
    ax.set_xlabel("volume of the mesh minus the true volume (of the whole element, or of its part above the ground), %")
    ax.grid(axis="x", alpha=0.3)
    ax.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=2, fontsize=8, frameon=False)
    return _png(figure)


def timing_figure(steps: Sequence[tuple[str, float]] | Sequence, memory: bool = True) -> bytes:
    """Bars per step: seconds (left) and memory (right), MiB.

    steps : :class:`bridgetwin.evaluate.timing.StepRecord` objects, or (name, seconds)
    pairs (then only seconds are drawn)."""
    plt = _pyplot()
    records = [s if hasattr(s, "seconds") else _Pair(*s) for s in steps]
    draw_memory = memory and any(getattr(r, "peak_rss_mib", None) is not None for r in records)
    figure, axes = plt.subplots(1, 2 if draw_memory else 1, figsize=(9 if draw_memory else 6, 0.45 * len(records) + 1.4),
                                squeeze=False, sharey=True)
    names = [r.name for r in records][::-1]
    y = np.arange(len(records))
    reused = [getattr(r, "reused", False) for r in records][::-1]
    ax = axes[0, 0]
    ax.barh(y, [r.seconds for r in records][::-1], color=["#b9c7da" if u else "#4a7ab5" for u in reused])
    ax.set_yticks(y, names)
    ax.set_xlabel("wall-clock time [s]")
    from matplotlib.patches import Patch

    handles = [Patch(color="#4a7ab5", label="ran in this run")]
    if any(reused):
        handles.append(Patch(color="#b9c7da", label="reused (time of the earlier run)"))
    ax.legend(handles=handles, loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=2, fontsize=8, frameon=False)
    if draw_memory:
        ax = axes[0, 1]
        peak = np.array([np.nan if r.peak_rss_mib is None else r.peak_rss_mib for r in records][::-1])
        added = np.array([np.nan if r.added_mib is None else r.added_mib for r in records][::-1])
        ax.barh(y, peak, color="#c9d9c4", label="peak memory of the process during the step")
        ax.barh(y, added, color="#3f8f3a", height=0.45, label="of which added by the step")
        ax.tick_params(axis="y", labelleft=False)
        ax.set_xlabel("resident memory [MiB]")
        ax.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=1, fontsize=8, frameon=False)
    return _png(figure)


@dataclass(frozen=True)
class _Pair:
    name: str
    seconds: float
