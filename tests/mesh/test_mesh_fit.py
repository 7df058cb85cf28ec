import cv2
import numpy as np
import pytest
import shapely

from bridgetwin.axis.frame import axis_frame
from bridgetwin.core.types import Alignment, Template
from bridgetwin.evaluate.mesh import point_mesh_distance
from bridgetwin.mesh.config import FitConfig, MeshConfig
from bridgetwin.mesh.fit import fit_profiles_to_points
from bridgetwin.mesh.geometry import is_watertight, mesh_volume
from bridgetwin.mesh.profile import profile_of, profiles_from_template
from bridgetwin.mesh.objects import SweepHint, mesh_instance

#: a New-Jersey-like barrier: two sloped faces on each side, flat top, base on the deck
BARRIER = np.array(
    [[-0.30, 0.0], [0.30, 0.0], [0.30, 0.075], [0.19, 0.25], [0.075, 0.81],
     [-0.075, 0.81], [-0.19, 0.25], [-0.30, 0.075]]
)
LENGTH = 30.0


def curved_axis(radius=150.0):
    angle = np.linspace(0.0, LENGTH / radius, 40)
    return axis_frame(Alignment(np.column_stack([radius * np.sin(angle), radius * (1 - np.cos(angle)), np.zeros(40)])))


def drawn_template(outline: np.ndarray, pixel: float, holes=()) -> Template:
    """The mask a user draws: pixels whose centre is inside the section, grown one pixel."""
    t0, h1 = outline[:, 0].min() - 4 * pixel, outline[:, 1].max() + 4 * pixel
    cols = int(np.ceil((outline[:, 0].max() + 4 * pixel - t0) / pixel))
    rows = int(np.ceil((h1 - outline[:, 1].min() + 4 * pixel) / pixel))
    r, c = np.indices((rows, cols))
    centres = shapely.points(t0 + (c.ravel() + 0.5) * pixel, h1 - (r.ravel() + 0.5) * pixel)
    inside = shapely.contains(shapely.Polygon(outline, list(holes)), centres).reshape(rows, cols)
    mask = cv2.dilate(inside.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
    return Template(mask.astype(np.uint8) * 255, mask, "road_divider", pixel, anchor=(t0, h1), name="drawn")


def scanned_faces(outline: np.ndarray, rng, count=40000, noise=0.003, skip_bottom=True) -> np.ndarray:
    """(N, 3) station/offset/height points on the outline's faces (the base on the deck,
    edge 0, is never seen), with Gaussian noise."""
    a, b = outline, np.roll(outline, -1, axis=0)
    edges = np.arange(1 if skip_bottom else 0, len(outline))
    length = np.linalg.norm(b[edges] - a[edges], axis=1)
    pick = rng.choice(edges, count, p=length / length.sum())
    u = rng.uniform(0, 1, count)[:, None]
    th = a[pick] + u * (b[pick] - a[pick]) + rng.normal(0, noise, (count, 2))
    return np.column_stack([rng.uniform(0, LENGTH, count), th])


@pytest.mark.parametrize("pixel", [0.10, 0.05])
def test_a_profile_fitted_to_the_points_deviates_less_than_the_drawn_template(rng, pixel):
    axis = curved_axis()
    sth = scanned_faces(BARRIER, rng)
    xyz = axis.from_sth(sth)
    hint = SweepHint(template=drawn_template(BARRIER, pixel))
    fitted = mesh_instance(xyz, "road_divider", 1, "sweep", axis, hint)
    drawn = mesh_instance(xyz, "road_divider", 1, "sweep", axis, hint, MeshConfig(fit=FitConfig(fit_profile=False)))
    assert fitted.ok and drawn.ok and is_watertight(fitted.mesh)
    deviation = {
        name: point_mesh_distance(xyz[:5000], r.mesh.vertices, r.mesh.faces).mean()
        for name, r in (("fitted", fitted), ("drawn", drawn))
    }
    assert deviation["fitted"] < 0.005  # metres; the points have 3 mm noise
    assert deviation["fitted"] < 0.5 * deviation["drawn"]
    true_volume = shapely.Polygon(BARRIER).area * LENGTH
    assert mesh_volume(fitted.mesh) == pytest.approx(true_volume, rel=0.05)
    assert "edges fitted to the points" in fitted.params["profile"]


def test_an_edge_whose_points_bend_is_split_at_the_bend(rng):
    # the template is a plain rectangle; the points show a roof with a ridge
    roof = np.array([[-1.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.3], [-1.0, 1.0]])
    box = np.array([[-1.0, 0.0], [1.0, 0.0], [1.0, 1.15], [-1.0, 1.15]])
    template = drawn_template(box, 0.1)
    th = scanned_faces(roof, rng)[:, 1:]
    profiles = profiles_from_template(template, 0.01, shrink=1.0)
    fitted, report = fit_profiles_to_points(profiles, th, 0.1, MeshConfig(fit=FitConfig(fit_max_turn_deg=30.0)))
    assert report.splits >= 1 and not report.kept_template
    ridge = fitted[0].outer[np.argmax(fitted[0].outer[:, 1])]
    assert ridge == pytest.approx([0.0, 1.3], abs=0.03)
    # an exact design section has no merged faces: its edges move, its corners stay its own
    exact, report = fit_profiles_to_points(profiles, th, 0.1, MeshConfig(fit=FitConfig(fit_max_turn_deg=30.0)),
                                           exact=True)
    assert report.splits == 0 and len(exact[0].outer) == len(profiles[0].outer)


def test_the_exact_design_section_of_a_barrier_is_swept_onto_its_points(rng):
    axis = curved_axis()
    sth = scanned_faces(BARRIER, rng)
    drawn = drawn_template(BARRIER, 0.10)
    t0, h0 = drawn.anchor
    exact = Template(drawn.image, drawn.mask, "road_divider", 0.10, anchor=drawn.anchor, name="exact",
                     section=((BARRIER - (t0, h0),),))
    result = mesh_instance(axis.from_sth(sth), "road_divider", 1, "sweep", axis, SweepHint(template=exact))
    assert result.ok and is_watertight(result.mesh)
    assert mesh_volume(result.mesh) == pytest.approx(shapely.Polygon(BARRIER).area * LENGTH, rel=0.01)
    assert point_mesh_distance(axis.from_sth(sth[:5000]), result.mesh.vertices, result.mesh.faces).mean() < 0.004


def test_a_void_no_scanner_sees_keeps_the_templates_outline(rng):
    outer = np.array([[-2.0, -2.0], [2.0, -2.0], [2.0, 0.0], [-2.0, 0.0]])
    void = np.array([[-1.6, -1.7], [-1.6, -0.3], [1.6, -0.3], [1.6, -1.7]])
    template = drawn_template(outer, 0.1, [void])
    profiles = profiles_from_template(template, 0.01, shrink=1.0)
    fitted, report = fit_profiles_to_points(profiles, scanned_faces(outer, rng)[:, 1:], 0.1)
    assert not report.kept_template and len(fitted[0].holes) == 1
    assert np.array_equal(fitted[0].holes[0], profiles[0].holes[0])
    # the outer faces land on the points: 4 m x 2 m less the void
    assert fitted[0].area == pytest.approx(8.0 - shapely.Polygon(profiles[0].holes[0]).area, rel=0.01)


def test_points_far_from_every_edge_do_not_move_the_outline(rng):
    template = drawn_template(BARRIER, 0.1)
    profiles = profiles_from_template(template, 0.01, shrink=1.0)
    th = scanned_faces(BARRIER, rng)[:, 1:]
    clump = rng.uniform([1.0, 0.2], [1.4, 0.6], (3000, 2))  # another element's points
    clean, _ = fit_profiles_to_points(profiles, th, 0.1)
    mixed, _ = fit_profiles_to_points(profiles, np.vstack([th, clump]), 0.1)
    assert shapely.Polygon(mixed[0].outer).symmetric_difference(shapely.Polygon(clean[0].outer)).area < 1e-3


def test_an_edge_seen_only_where_other_faces_meet_it_keeps_its_place(rng):
    """A slab 4 m wide and 0.3 m deep whose top no scanner saw (a pavement lies on it):
    only its sides and soffit were scanned, and a few points of what stands on it lie by
    its two top corners and by a kerb 1.5 m in, a little above the top. Their spread is the
    top's whole width, but they cover a few short pieces of it: the top keeps the design's
    place, and the section its area."""
    outer = np.array([[-2.0, -0.3], [2.0, -0.3], [2.0, 0.0], [-2.0, 0.0]])
    profiles = [profile_of(shapely.Polygon(outer))]
    sides = scanned_faces(outer, rng, skip_bottom=False)[:, 1:]
    sides = sides[sides[:, 1] < -0.02]  # the top face unseen
    lent = np.vstack([rng.uniform([t - 0.03, 0.01], [t + 0.03, 0.08], (150, 2)) for t in (-1.99, -0.5, 1.99)])
    fitted, _ = fit_profiles_to_points(profiles, np.vstack([sides, lent]), 0.1, exact=True)
    assert fitted[0].outer[:, 1].max() == pytest.approx(0.0, abs=0.005)
    assert fitted[0].area == pytest.approx(1.2, rel=0.01)


def test_a_face_under_another_element_is_not_fitted_to_the_few_points_lent_it(rng):
    """The same slab, its top under a pavement: segmentation lent it 100 of the
    pavement's points, 4-8 cm above its top and spread over its whole width. They cover
    the top, but 200 times less densely than the scanned faces: the top keeps the
    design's place."""
    outer = np.array([[-2.0, -0.3], [2.0, -0.3], [2.0, 0.0], [-2.0, 0.0]])
    profiles = [profile_of(shapely.Polygon(outer))]
    sides = scanned_faces(outer, rng, skip_bottom=False)[:, 1:]
    sides = sides[sides[:, 1] < -0.02]
    lent = rng.uniform([-2.0, 0.04], [2.0, 0.08], (100, 2))
    fitted, _ = fit_profiles_to_points(profiles, np.vstack([sides, lent]), 0.1, exact=True)
    assert fitted[0].outer[:, 1].max() == pytest.approx(0.0, abs=0.005)
