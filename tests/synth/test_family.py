"""The family of bridge types: every preset builds closed truth meshes of ontology classes
with design templates for each class, `synth random` draws valid, seeded bridges, and a
small scan of each new type sees every class."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest
import trimesh

from bridgetwin.core.errors import ParameterError
from bridgetwin.synth.bridge import build_bridge
from bridgetwin.synth.family import (
    FAMILY_PRESETS,
    BeamSlabDeck,
    FamilyParams,
    Geometry,
    Guardrail,
    apply_family_overrides,
    ontology_keys,
    random_params,
)
from bridgetwin.synth.family_bridge import box_profile
from bridgetwin.synth.params import apply_overrides, preset
from bridgetwin.synth.scan import ScanConfig, simulate_scan
from bridgetwin.synth.solids import section as cross_section
from bridgetwin.synth.templates import design_templates


def _closed(element) -> bool:
    mesh = trimesh.Trimesh(element.vertices - element.vertices.mean(axis=0), element.faces, process=False)
    return mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0


@pytest.fixture(scope="module", params=sorted(FAMILY_PRESETS))
def built(request):
    bridge = build_bridge(FAMILY_PRESETS[request.param])
    return bridge, design_templates(bridge)


def test_every_family_preset_builds_closed_meshes_of_ontology_classes(built):
    bridge, _ = built
    keys = ontology_keys()
    assert bridge.elements
    for element in bridge.elements:
        assert element.class_name in keys, element.name
        assert _closed(element), element.name
    assert {"back_wall", "wing_wall", "approach_slab"} <= set(bridge.counts())
    assert bridge.counts()["wing_wall"] == 4 and bridge.counts()["approach_slab"] == 2


def test_every_element_class_of_a_family_preset_has_a_design_template(built):
    bridge, templates = built
    assert set(bridge.counts()) == {t.class_name for t in templates}
    names = [t.name for t in templates]
    assert len(names) == len(set(names))
    for template in templates:
        assert template.mask.any() and template.image.any(), template.name
        assert template.mask.shape == template.image.shape


def test_the_axis_reaches_over_both_abutments_to_the_approach_slab_ends():
    bridge = build_bridge(preset("beam-slab"))
    frame = bridge.frame()
    for slab in bridge.of_class("approach_slab"):
        s = frame.to_sth(slab.vertices)[:, 0]
        assert s.min() >= -1e-6 and s.max() <= frame.length + 1e-6


def test_beam_slab_girders_sit_under_the_slab_and_on_the_pier_caps():
    p = preset("beam-slab")
    bridge = build_bridge(p)
    frame = bridge.frame()
    girders = bridge.of_class("girder")
    assert len(girders) == p.deck.girders
    slab_bottom = frame.to_sth(bridge.of_class("deck_slab")[0].vertices)[:, 2].min()
    for girder in girders:
        sth = frame.to_sth(girder.vertices)
        assert sth[:, 2].min() == pytest.approx(-p.deck.depth, abs=0.01)
        assert sth[:, 2].max() <= -p.deck.slab_thickness + 0.01 and sth[:, 2].max() > slab_bottom - 0.01
    for cap in bridge.of_class("pier_cap"):
        assert frame.to_sth(cap.vertices)[:, 2].max() == pytest.approx(-p.deck.depth, abs=0.01)
    assert len(bridge.of_class("pier")) == p.pier.columns * (p.spans - 1)


def test_two_cell_box_has_two_cells_and_hammerhead_piers_with_their_heads():
    p = preset("box-2cell")
    bridge = build_bridge(p)
    box = bridge.of_class("box_girder")[0]
    outer, cells = box_profile(p, p.deck)
    section = cross_section(outer, cells)
    assert len(cells) == 2 and section.num_contour() == 3  # the outline and two cells
    volume = trimesh.Trimesh(box.vertices - box.vertices.mean(axis=0), box.faces, process=False).volume
    assert volume == pytest.approx(section.area() * p.length, rel=0.01)
    piers = bridge.of_class("pier")
    assert len(piers) == p.spans - 1 and "pier_cap" not in bridge.counts()
    for pier in piers:
        width = np.ptp(pier.vertices[:, :2] @ np.array([[1.0], [0.0]]))  # plan extent, CRS
        assert width > p.pier.column_size * 0.99


def test_overrides_reach_into_the_parts_and_unknown_keys_are_named():
    p = apply_overrides(preset("beam-slab"), ["deck.girders=6", "geometry.spans=25,30", "terrain_roughness=0.1"])
    assert p.deck.girders == 6 and p.geometry.spans == (25.0, 30.0) and p.terrain_roughness == 0.1
    assert len(build_bridge(p).of_class("girder")) == 6
    with pytest.raises(ParameterError, match="deck.colour"):
        apply_family_overrides(p, ["deck.colour=red"])
    with pytest.raises(ParameterError, match="wheels"):
        apply_family_overrides(p, ["wheels.count=4"])


@pytest.mark.parametrize("make, field", [
    (lambda: Geometry(spans=(30.0,) * 9), "geometry.spans"),
    (lambda: Geometry(spans=(10.0, 5.0)), "geometry.spans"),
    (lambda: BeamSlabDeck(girders=9), "deck.girders"),
    (lambda: BeamSlabDeck(width=6.0, girders=8), "deck.girders"),
    (lambda: FamilyParams(geometry=Geometry(height=4.0)), "geometry.height"),
])
def test_impossible_parameters_are_refused_by_name(make, field):
    with pytest.raises(ParameterError, match=field.replace(".", r"\.")):
        make()


def test_invalid_part_values_are_refused_by_name():
    with pytest.raises(ParameterError, match=r"geometry\.radius"):
        Geometry(radius=100.0)
    with pytest.raises(ParameterError, match=r"geometry\.skew_deg"):
        Geometry(skew_deg=40.0)
    with pytest.raises(ParameterError, match=r"deck\.slab_class"):
        BeamSlabDeck(slab_class="bridge_deck")


def test_random_draws_are_valid_in_the_family_ranges_and_vary_with_the_seed():
    drawn = [random_params(seed) for seed in range(150)]
    kinds = {(type(p.deck).__name__, type(p.pier).__name__) for p in drawn}
    assert len(kinds) >= 8
    for p in drawn:
        g = p.geometry
        assert 1 <= len(g.spans) <= 8 and 20 <= sum(g.spans) <= 400
        assert not math.isfinite(g.radius) or abs(g.radius) >= 150
        assert abs(g.skew_deg) <= 30 and abs(g.grade_percent) <= 6 and g.cross_fall_percent == 2.5
    assert random_params(7) == random_params(7)
    assert len({repr(p) for p in drawn[:20]}) == 20


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_random_bridges_build_closed_meshes_and_templates(seed):
    bridge = build_bridge(random_params(seed))
    assert all(_closed(e) for e in bridge.elements)
    assert set(bridge.counts()) == {t.class_name for t in design_templates(bridge)}


def _synth(*args):
    return subprocess.run(
        [sys.executable, "-c", "from bridgetwin.cli import main; main()", "synth", *args],
        capture_output=True, text=True,
    )


def test_synth_random_is_reproducible_by_seed_and_varies_between_seeds(tmp_path):
    runs = {}
    for name, seed in (("a", "4"), ("b", "4"), ("c", "5")):
        result = _synth("random", "--seed", seed, "-o", str(tmp_path / name), "--no-scan")
        assert result.returncode == 0, result.stderr
        runs[name] = json.loads((tmp_path / name / "truth" / "truth.json").read_text())
    assert runs["a"] == runs["b"]
    assert runs["a"]["params"] != runs["c"]["params"]
    assert runs["a"]["params"]["name"] == "random-4" and runs["a"]["params"]["deck"]["type"]
    for name in runs["a"]["elements"]:
        assert (tmp_path / "a" / "truth" / f"{name}.ply").is_file()
    assert len(list((tmp_path / "a" / "templates").glob("*.json"))) >= len(runs["a"]["instances"])


SHORT = ["geometry.spans=12,12", "geometry.height=8", "abutment.wing_length=3", "abutment.approach_length=3"]


@pytest.mark.parametrize("name", sorted(FAMILY_PRESETS))
def test_a_coarse_scan_of_each_type_sees_every_element_class(name):
    p = apply_overrides(preset(name), SHORT)
    bridge = build_bridge(p, np.random.default_rng(1))
    cloud = simulate_scan(bridge, ScanConfig(spacing=0.25, vegetation_per_100m=0.0, ground_station_spacing=15.0))
    seen = {cloud.classes[int(k)] for k in np.unique(cloud.label)}
    assert set(bridge.counts()) <= seen, set(bridge.counts()) - seen
    assert "ground" in seen


def test_a_voided_slab_is_one_closed_solid_lighter_by_its_voids():
    solid = preset("slab-wall")
    voided = apply_overrides(solid, ["deck.voids=6", "deck.void_diameter=0.45"])
    volumes = []
    for p in (solid, voided):
        slab = build_bridge(p).of_class("deck_slab")[0]
        assert _closed(slab)
        volumes.append(trimesh.Trimesh(slab.vertices - slab.vertices.mean(axis=0), slab.faces).volume)
    d = voided.deck
    expected = d.voids * math.pi * (d.void_diameter / 2) ** 2 * (voided.length - 2 * d.void_end)
    assert volumes[0] - volumes[1] == pytest.approx(expected, rel=0.02)


def test_a_steel_guardrail_is_one_closed_element_per_deck_edge():
    p = apply_overrides(preset("box-column"), [])
    p = FamilyParams(**{**{f: getattr(p, f) for f in p.__dataclass_fields__}, "barrier": Guardrail()})
    rails = build_bridge(p).of_class("guardrail")
    assert len(rails) == 2 and all(_closed(r) for r in rails)
