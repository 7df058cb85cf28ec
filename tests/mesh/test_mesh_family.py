"""Element types of the synthetic bridge family are meshed as closed solids near their
true volume: a railing as its rails and posts (not as a wall as high as its posts), a
girder of four drawn once, a skewed slab cut at its skewed ends, a wing wall from its
side face."""

import numpy as np
import pytest

from bridgetwin.evaluate.mesh import volume_above_ground
from bridgetwin.mesh.config import MeshConfig, SweepConfig
from bridgetwin.mesh.geometry import is_watertight, mesh_volume
from bridgetwin.mesh.objects import hints_from_templates, instances, mesh_instance
from bridgetwin.synth.run import synthesize


def _meshed(made, class_name, config=MeshConfig()):
    """(result, true element) of every instance of ``class_name``, true labels."""
    cloud, axis = made.cloud, made.bridge.frame()
    hints = hints_from_templates(cloud, made.templates, axis)
    truth = {e.name: e for e in made.bridge.elements}
    out = []
    for name, number, members in instances(cloud):
        if name == class_name:
            result = mesh_instance(cloud.xyz[members], name, number, "auto", axis,
                                   hints.get(f"{name}_{number}"), config)
            out.append((result, truth[f"{name}_{number}"]))
    assert out, f"no {class_name} in the scan"
    return out


def _true_volume(element) -> float:
    return abs(float(element.to_trimesh().volume))


@pytest.fixture(scope="module")
def beam_slab():
    """A 20 m beam-and-slab bridge (slab on 4 T-girders, railings with posts every 2.5 m),
    scanned at 0.1 m."""
    return synthesize("beam-slab", overrides={"geometry.spans": "20"}, scan_options={"spacing": 0.1})


def test_a_railing_is_its_rails_and_posts_near_the_true_volume(beam_slab):
    posts = len(np.arange(0, 20.0 - 0.3, 2.5)) + 1
    for result, truth in _meshed(beam_slab, "railing"):
        assert result.ok and is_watertight(result.mesh)
        assert result.params["rails"] == 2
        assert abs(result.params["posts"] - posts) <= 1
        true = _true_volume(truth)
        assert mesh_volume(result.mesh) == pytest.approx(true, rel=0.12)


def test_a_railing_along_an_axis_that_wanders_keeps_its_section(beam_slab):
    """An estimated axis wanders a few centimetres off the design's in plan and height:
    the railing's points, seen in its frame, wander with it, and its rails are followed
    piece by piece rather than taken as one section smeared over the wander."""
    cloud, axis = beam_slab.cloud, beam_slab.bridge.frame()
    truth = {e.name: e for e in beam_slab.bridge.elements}
    for name, number, members in instances(cloud):
        if name != "railing":
            continue
        sth = axis.to_sth(cloud.xyz[members])
        wander = np.column_stack([0.04 * np.sin(sth[:, 0] / 3.0), 0.02 * np.cos(sth[:, 0] / 4.0)])
        sth[:, 1:] += wander
        result = mesh_instance(axis.from_sth(sth), name, number, "auto", axis, None, MeshConfig())
        assert result.ok and is_watertight(result.mesh) and result.params["rails"] == 2
        assert mesh_volume(result.mesh) == pytest.approx(_true_volume(truth[f"{name}_{number}"]), rel=0.12)


def test_without_posts_a_railing_is_one_section_and_misses_its_posts(beam_slab):
    """The same railing with post detection switched off (no post repeats at a spacing of
    at least 10 posts) is swept as one section all along, its design section between the
    posts: its posts are missing, far below its true volume (with them found, it is
    within 12 %)."""
    config = MeshConfig(sweep=SweepConfig(posts_min_count=1000))
    result, truth = _meshed(beam_slab, "railing", config)[0]
    assert "posts" not in result.params
    assert mesh_volume(result.mesh) < 0.85 * _true_volume(truth)


def test_every_girder_takes_the_one_girder_template_at_its_own_offset(beam_slab):
    meshed = _meshed(beam_slab, "girder")
    assert len(meshed) == 4
    for result, truth in meshed:
        assert result.ok and is_watertight(result.mesh)
        assert result.params["completion"]["status"] == "design"
        assert mesh_volume(result.mesh) == pytest.approx(_true_volume(truth), rel=0.08)


def test_a_wing_wall_keeps_the_section_its_side_face_shows(beam_slab):
    """Its inner face is seen below the terrain surface the truth is cut by (the fill
    between the wing walls is open in the scan): the mesh lies between the true volume
    above that surface and the whole true volume, on its points."""
    from bridgetwin.evaluate.mesh import evaluate_mesh

    for result, truth in _meshed(beam_slab, "wing_wall"):
        assert result.ok and is_watertight(result.mesh)
        above = volume_above_ground(truth, beam_slab.bridge.terrain)
        assert 0.95 * above <= mesh_volume(result.mesh) <= 1.02 * _true_volume(truth)
        members = [m for n, k, m in instances(beam_slab.cloud) if (n, k) == ("wing_wall", result.instance)][0]
        check = evaluate_mesh(result.mesh, beam_slab.cloud.xyz[members], None, "auto", 0.0, 5000)
        assert check.mean_deviation < 0.02


@pytest.fixture(scope="module")
def skewed_slab():
    """A 20 m solid slab bridge at 20° skew, scanned at 0.1 m."""
    return synthesize("slab-wall", overrides={"geometry.spans": "20"}, scan_options={"spacing": 0.1})


def test_a_skewed_slab_is_cut_at_its_skewed_ends(skewed_slab):
    result, truth = _meshed(skewed_slab, "deck_slab")[0]
    assert result.ok and is_watertight(result.mesh)
    assert len(result.params["skewed_ends"]) == 2
    assert mesh_volume(result.mesh) == pytest.approx(_true_volume(truth), rel=0.05)
    square = _meshed(skewed_slab, "deck_slab", MeshConfig(sweep=SweepConfig(trim_skewed_ends=False)))[0][0]
    assert mesh_volume(square.mesh) > mesh_volume(result.mesh) * 1.03


@pytest.fixture(scope="module")
def composite():
    """The composite-curved preset (steel-concrete composite girders, 145 m in three spans,
    piers of columns under a cap whose cantilevers taper to their tips), scanned at
    0.1 m: its caps' side faces show 57-61 % of their section."""
    return synthesize("composite-curved", scan_options={"spacing": 0.1})


def test_a_pier_cap_is_cut_to_its_tapered_outline_across_the_bridge(composite):
    """The cap's side faces show its section along the bridge only down to where the
    girders and columns hide it, so that section is filled down to its lowest point; its
    front face shows the cantilevers tapering. Filled down alone, the cap came out 23 %
    too large."""
    from dataclasses import replace

    from bridgetwin.mesh.config import AcrossConfig

    # this scan's side faces show 48-49 % of the section, the preset's bench scan 57-61 %
    sides = MeshConfig(across=replace(AcrossConfig(), across_side_share=0.4))
    for result, truth in _meshed(composite, "pier_cap", sides):
        assert result.ok and is_watertight(result.mesh)
        assert result.params["trimmed"].startswith("to its outline across the bridge")
        assert abs(mesh_volume(result.mesh) / _true_volume(truth) - 1) < 0.05
