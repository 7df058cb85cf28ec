"""A small seeded synthetic bridge for the segment tests: a box girder with guardrails,
piers with bearings and flat ground, scanned as points on the element outlines, along a
straight or curved axis; plus design templates cut from its design cross-section."""

from __future__ import annotations

import cv2
import numpy as np

from bridgetwin.axis import axis_frame
from bridgetwin.core.classes import DEFAULT_CLASSES
from bridgetwin.core.types import Alignment, PointCloud, Template
from bridgetwin.segment.raster import occupancy_image

GIRDER = np.array(
    [(-6, 0), (6, 0), (6, -0.3), (3, -0.5), (2.5, -2.5), (-2.5, -2.5), (-3, -0.5), (-6, -0.3)], float
)
GUARD_LEFT = np.array([(-5.9, 0), (-5.7, 0), (-5.7, 1.0), (-5.9, 1.0)], float)
GUARD_RIGHT = GUARD_LEFT * [-1, 1]
PIER = np.array([(-1, -2.8), (1, -2.8), (1, -11.0), (-1, -11.0)], float)
BEARING_LEFT = np.array([(-1.5, -2.5), (-0.9, -2.5), (-0.9, -2.8), (-1.5, -2.8)], float)
BEARING_RIGHT = BEARING_LEFT * [-1, 1]
GROUND_H = -11.0


def outline_points(polygon: np.ndarray, spacing: float) -> np.ndarray:
    """(M, 2) points every ``spacing`` metres along a closed polygon's edges."""
    out = []
    for a, b in zip(polygon, np.roll(polygon, -1, axis=0)):
        n = max(int(np.linalg.norm(b - a) / spacing), 1)
        f = np.arange(n) / n
        out.append(a + f[:, None] * (b - a))
    return np.concatenate(out)


def curved_alignment(length: float, radius: float | None, z: float = 20.0) -> Alignment:
    if radius is None:
        return Alignment(np.array([[1000.0, 2000.0, z], [1000.0 + length, 2000.0, z + 1.0]]))
    a = np.linspace(0.0, length / radius, 200)
    return Alignment(
        np.column_stack([1000 + radius * np.sin(a), 2000 + radius - radius * np.cos(a), z + 0.01 * radius * a])
    )


def make_bridge(
    rng: np.random.Generator,
    length: float = 80.0,
    radius: float | None = None,
    piers: tuple[float, ...] = (25.0, 55.0),
    step: float = 0.25,
    spacing: float = 0.08,
    noise: float = 0.01,
    ground: bool = True,
):
    """(cloud with true labels and instances, true alignment)."""
    classes = DEFAULT_CLASSES
    ids = {name: key for key, name in classes.items()}
    parts = []  # (t, h, s, class id, instance)
    stations = np.arange(0.0, length, step)

    def extrude(polygon, s_values, name, instance):
        th = outline_points(polygon, spacing)
        th = th[th[:, 1] > GROUND_H + 0.5 * spacing]  # a face on the ground is never scanned
        s = np.repeat(s_values, len(th))
        tt = np.tile(th, (len(s_values), 1))
        parts.append((tt[:, 0], tt[:, 1], s, np.full(len(s), ids[name]), np.full(len(s), instance)))

    extrude(GIRDER, stations, "box_girder", 1)
    extrude(GUARD_LEFT, stations, "guardrail", 1)
    extrude(GUARD_RIGHT, stations, "guardrail", 2)
    for number, centre in enumerate(piers, start=1):
        extrude(PIER, stations[np.abs(stations - centre) <= 0.75], "pier", number)
        around = stations[np.abs(stations - centre) <= 0.3]
        extrude(BEARING_LEFT, around, "bearing", 2 * number - 1)
        extrude(BEARING_RIGHT, around, "bearing", 2 * number)
    if ground:
        g_s = rng.uniform(-5, length + 5, 40000)
        g_t = rng.uniform(-20, 20, 40000)
        parts.append((g_t, np.full(40000, GROUND_H), g_s, np.full(40000, ids["ground"]), np.zeros(40000)))
    t = np.concatenate([p[0] for p in parts])
    h = np.concatenate([p[1] for p in parts])
    s = np.concatenate([p[2] for p in parts])
    alignment = curved_alignment(length, radius)
    frame = axis_frame(alignment)
    sth = np.column_stack([s, t, h]) + rng.normal(0, noise, (len(s), 3))
    xyz = frame.from_sth(sth)
    label = np.concatenate([p[3] for p in parts]).astype(np.uint8)
    instance = np.concatenate([p[4] for p in parts]).astype(np.int32)
    return PointCloud(xyz, label=label, instance=instance, classes=classes), alignment


def design_template(
    name: str, class_name: str, element: np.ndarray, window: tuple[float, float, float, float],
    expected_count: int | None = None, pixel_size: float = 0.10,
) -> Template:
    """A design template: occupancy of every outline in ``window`` (t_min, h_min, t_max,
    h_max), mask = the filled ``element`` polygon."""
    t_min, h_min, t_max, h_max = window
    shape = (int(round((h_max - h_min) / pixel_size)), int(round((t_max - t_min) / pixel_size)))
    outlines = np.concatenate(
        [outline_points(p, 0.02) for p in (GIRDER, GUARD_LEFT, GUARD_RIGHT, PIER, BEARING_LEFT, BEARING_RIGHT)]
    )
    image = occupancy_image(outlines[:, 0], outlines[:, 1], pixel_size, t_min, h_max, shape)
    pixels = np.stack([(element[:, 0] - t_min) / pixel_size, (h_max - element[:, 1]) / pixel_size], axis=1)
    mask = np.zeros(shape, np.uint8)
    cv2.fillPoly(mask, [np.round(pixels).astype(np.int32)], 1)
    edge = occupancy_image(
        outline_points(element, 0.02)[:, 0], outline_points(element, 0.02)[:, 1], pixel_size, t_min, h_max, shape
    )
    return Template(image, (mask > 0) | (edge > 0), class_name, pixel_size, name=name,
                    expected_count=expected_count, anchor=(t_min, h_max))


def design_templates() -> list[Template]:
    """Girder, guardrails and pier; the bearings stay in the cloud as unsearched clutter."""
    return [
        design_template("box_girder", "box_girder", GIRDER, (-6.5, -3.0, 6.5, 0.5), 1),
        design_template("guardrail_left", "guardrail", GUARD_LEFT, (-6.5, -0.8, -4.5, 1.3), 1),
        design_template("guardrail_right", "guardrail", GUARD_RIGHT, (4.5, -0.8, 6.5, 1.3), 1),
        design_template("pier", "pier", PIER, (-3.0, -11.5, 3.0, -2.0), 1),
    ]


def element_match(mask: np.ndarray, origin: tuple[int, int], section: int = 0, class_name: str = "bearing",
                  score: float = 0.9):
    """An accepted cross-section match of an element whose (h, w) bool ``mask`` has its
    top-left at ``origin`` (row, col) of slice ``section``."""
    from bridgetwin.segment.match import Match

    return Match("cross", section, class_name, class_name, score, int(origin[0]), int(origin[1]), mask, 0.0, 1.0,
                 "accepted")
