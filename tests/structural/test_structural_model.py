"""The analytical model derived from a small bridge's meshes, its IFC form and its analysis."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from structural_bridge import DECK_TOP, DEPTH, WALL, WIDTH, small_bridge

from bridgetwin.core.errors import StructuralError
from bridgetwin.structural.objects import derive_model, elements_from_meshes
from bridgetwin.structural.solve import permanent_cases, solve, traffic_cases
from bridgetwin.structural.config import TrafficOptions


def test_the_deck_becomes_members_on_the_centroid_line_with_the_cut_section(analytical):
    deck = [analytical.members[i] for i in analytical.deck_members]
    assert len(deck) == 2 * 8 + 2  # 8 per span and the two overhangs
    section = analytical.sections[deck[5].section]
    hollow = WIDTH * DEPTH - (WIDTH - 2 * WALL) * (DEPTH - 2 * WALL)
    assert section.area == pytest.approx(hollow, rel=1e-6)
    assert section.iy == pytest.approx((WIDTH * DEPTH**3 - (WIDTH - 2 * WALL) * (DEPTH - 2 * WALL) ** 3) / 12, rel=1e-6)
    z = [analytical.nodes[m.start].xyz[2] for m in deck]
    assert np.allclose(z, 400.0 + DECK_TOP - DEPTH / 2, atol=1e-6)  # symmetric box: centroid at mid-depth


def test_bearings_get_one_fixed_line_and_one_guide_per_line(analytical):
    conditions = {b.element: b.condition for b in analytical.bearings}
    assert sorted(conditions.values()) == ["fixed", "free", "free", "guided", "guided", "guided"]
    fixed = [b for b in analytical.bearings if b.condition == "fixed"]
    assert fixed[0].stands_on == "pier_1"
    assert {s.element for s in analytical.supports} == {"abutment_1", "abutment_2", "pier_1"}


def test_the_reactions_equal_the_loads_from_volumes_and_densities(analytical, ontology):
    cases = permanent_cases(analytical) | traffic_cases(analytical, TrafficOptions())
    combos = {name: {name: 1.0} for name in cases}
    results = solve(analytical, cases, combos)
    concrete = ontology.material("Spannbeton").mass_density * 9.80665
    hollow = WIDTH * DEPTH - (WIDTH - 2 * WALL) * (DEPTH - 2 * WALL)
    deck_weight = sum(l.value * analytical.length(l.member) for l in analytical.line_loads
                      if l.element == "box_girder_1")
    assert deck_weight == pytest.approx(hollow * 40.0 * concrete, rel=1e-6)
    for combo in results.combos.values():
        assert combo.relative_error <= 1e-6


def test_lm1_loads_the_span_it_is_placed_for():
    traffic = TrafficOptions()
    assert traffic.lanes(11.0) == 3
    assert traffic.line_udl(11.0) == pytest.approx(3 * 9e3 + 3 * 2.5e3 * 2 + 2 * 2.5e3)
    assert traffic.tandem_axle(11.0) == pytest.approx(600e3)


def test_a_model_without_bearings_and_nothing_under_the_deck_is_refused(ontology):
    meshes = [m for m in small_bridge(bearings=False) if m.class_name not in ("pier", "abutment")]
    with pytest.raises(StructuralError, match="bridge.ifc: the model has no bearings"):
        derive_model(elements_from_meshes(meshes, ontology), ontology, source="bridge.ifc")


def test_a_deck_without_bearings_rests_on_what_touches_it(ontology):
    model = derive_model(elements_from_meshes(small_bridge(bearings=False), ontology), ontology, source="bridge.ifc")
    assert any("rests directly" in note for note in model.notes)
    assert {b.condition for b in model.bearings} == {"fixed"}
    assert len(model.support_stations) == 3
    result = solve(model, permanent_cases(model), {"G": {"self-weight": 1.0, "superimposed": 1.0}}).combos["G"]
    assert result.relative_error <= 1e-6


def test_a_model_without_deck_has_no_axis(ontology):
    elements = [e for e in elements_from_meshes(small_bridge(), ontology) if e.spec.structural_role != "deck"]
    with pytest.raises(StructuralError, match="no axis"):
        derive_model(elements, ontology, source="bridge.ifc")


def test_a_material_without_stiffness_is_named(ontology, tmp_path):
    from bridgetwin.model.ontology import default_ontology_path, load_ontology

    text = default_ontology_path().read_text(encoding="utf-8")
    text = text.replace("bt:youngsModulus 3.6e10 ; bt:shearModulus 1.5e10 ; ", "")
    path = tmp_path / "bridge.ttl"
    path.write_text(text, encoding="utf-8")
    changed = load_ontology(path)
    elements = elements_from_meshes(small_bridge(), changed)
    with pytest.raises(StructuralError, match="box_girder_1: material 'Spannbeton' has no stiffness"):
        derive_model(elements, changed, source="bridge.ifc")


def test_bearings_that_slide_everywhere_are_a_mechanism(ontology, tmp_path):
    from bridgetwin.model.ontology import default_ontology_path, load_ontology

    text = default_ontology_path().read_text(encoding="utf-8")
    text = text.replace("bt:restraintStiffness 1.0e9 ; bt:slidingStiffness 2.0e6", "bt:restraintStiffness 0.0 ; bt:slidingStiffness 0.0")
    path = tmp_path / "bridge.ttl"
    path.write_text(text, encoding="utf-8")
    changed = load_ontology(path)
    model = derive_model(elements_from_meshes(small_bridge(), changed), changed, source="bridge.ifc")
    with pytest.raises(StructuralError, match="bridge.ifc: the structure is a mechanism.*box_girder_1"):
        solve(model, permanent_cases(model), {"G": {"self-weight": 1.0}})


def test_the_structural_analysis_view_is_valid_ifc(analytical, bridge_ifc):
    import ifcopenshell
    import ifcopenshell.validate

    from bridgetwin.model.ifc4 import to_ifc4
    from bridgetwin.structural.ifc import write_analytical_model

    model = ifcopenshell.open(str(bridge_ifc))
    write_analytical_model(model, analytical)
    members = model.by_type("IfcStructuralCurveMember")
    assert len(members) == sum(m.kind != "bearing" for m in analytical.members)
    connections = model.by_type("IfcStructuralPointConnection")
    bearings = [c for c in connections if c.ObjectType in ("FIXED", "GUIDED", "FREE")]
    assert len(bearings) == 6
    assert len(model.by_type("IfcRelConnectsStructuralMember")) == 2 * len(members)
    assert {g.Name for g in model.by_type("IfcStructuralLoadCase")} == {"self-weight", "superimposed"}
    for f in (model, to_ifc4(model)[0]):
        logger = ifcopenshell.validate.json_logger()
        ifcopenshell.validate.validate(f, logger)
        assert [s for s in logger.statements if s.get("level") == "error"] == [], f.schema


def _cli(*args, cwd=None):
    src = Path(__file__).resolve().parents[2] / "src"
    return subprocess.run(
        [sys.executable, "-m", "bridgetwin.cli", *map(str, args)], capture_output=True, text=True, cwd=cwd,
        env={"PYTHONPATH": str(src), "PATH": "/usr/bin:/bin"}, timeout=600,
    )


def test_analyse_writes_results_for_a_project_output_folder(bridge_ifc):
    from typer.testing import CliRunner

    from bridgetwin.cli import app

    done = CliRunner().invoke(app, ["analyse", str(bridge_ifc.parent)])
    assert done.exit_code == 0, done.output
    summary = json.loads((bridge_ifc.parent / "structural" / "analysis.json").read_text())
    assert summary["max_relative_error"] <= 1e-6
    assert [s["span"] for s in summary["spans"]] == [1, 2]
    for name in ("bridge.ifc", "bridge-ifc4.ifc", "report.html", "along-axis.png"):
        assert (bridge_ifc.parent / "structural" / name).stat().st_size > 0


def test_analyse_of_a_folder_without_a_model_says_what_to_give(tmp_path):
    done = _cli("analyse", tmp_path)
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "not a project" in done.stderr


def test_a_bearing_type_given_in_the_model_overrides_the_layout_rule(bridge_ifc, ontology):
    import ifcopenshell
    import ifcopenshell.api.pset

    from bridgetwin.structural.objects import derive_from_ifc

    model = ifcopenshell.open(str(bridge_ifc))
    for bearing in model.by_type("IfcBearing"):
        pset = ifcopenshell.api.pset.add_pset(model, product=bearing, name="Pset_BearingCommon")
        accommodated = [bearing.Tag != "bearing_1", True, False]  # only bearing_1 is held along the axis
        ifcopenshell.api.pset.edit_pset(model, pset=pset, properties={"DisplacementAccommodated": accommodated})
    derived = derive_from_ifc(model, ontology, source="bridge.ifc")
    conditions = {b.element: b.condition for b in derived.bearings}
    assert conditions["bearing_1"] == "guided" and conditions["bearing_3"] == "free"


def test_a_deck_with_an_open_mesh_is_refused_naming_it(ontology):
    from bridgetwin.core.types import ElementMesh

    meshes = small_bridge()
    deck = meshes[0]
    normals = deck.to_trimesh().face_normals
    keep = ~np.isclose(normals[:, 2], 1.0)  # take the top faces away
    meshes[0] = ElementMesh(deck.vertices, deck.faces[keep], "box_girder", 1)
    with pytest.raises(StructuralError, match=r"box_girder_1 at station [0-9.]+ m: the section cannot be computed"):
        derive_model(elements_from_meshes(meshes, ontology), ontology, source="bridge.ifc")
