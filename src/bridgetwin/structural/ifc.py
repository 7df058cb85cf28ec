"""The analytical model as an IFC Structural Analysis View, composed with ifcopenshell.api.

Written into an existing bridge model (IFC4X3 or IFC4), next to the physical elements:

    IfcStructuralAnalysisModel (LOADING_3D)
      IfcStructuralCurveMember   deck, pier and rigid-link members; Edge topology in the
                                 'Reference' context; IfcMaterialProfileSet whose profile is
                                 the cut section with Pset_ProfileMechanical (A, Iy, Iz, J,
                                 centroid); IfcRelAssignsToProduct -> the physical element
      IfcStructuralPointConnection every node; bearings with an IfcBoundaryNodeCondition of
                                 their type (stiffness along / across the axis / vertical),
                                 supports (pier feet, abutment bearings) restrained
      IfcRelConnectsStructuralMember member -> connection at each end
      IfcStructuralLoadCase      self-weight, superimposed, LM1 span k: curve and point actions
      IfcStructuralResultGroup   optional: support reactions of each combination

Materials get Pset_MaterialMechanical (E, G, nu) and Pset_MaterialCommon (density).

Example::

    write_analytical_model(ifc_file, derive_from_ifc(ifc_file))
"""

from __future__ import annotations

import numpy as np

from bridgetwin.structural.objects import AnalyticalModel


def write_analytical_model(f, model: AnalyticalModel, cases=None, results=None):
    """Add ``model`` to the IFC file ``f``; ``cases`` (name -> solve.LoadCase, default the
    permanent ones) become load cases, ``results`` (solve.Results) result groups.
    Returns the IfcStructuralAnalysisModel."""
    from bridgetwin.structural.solve import permanent_cases

    writer = _Writer(f, model)
    writer.materials()
    writer.connections()
    writer.members()
    writer.loads(cases if cases is not None else permanent_cases(model))
    if results is not None:
        writer.results(results)
    writer.group()
    return writer.analysis


class _Writer:
    def __init__(self, f, model: AnalyticalModel) -> None:
        import ifcopenshell.api
        import ifcopenshell.api.context
        import ifcopenshell.api.geometry
        import ifcopenshell.api.group
        import ifcopenshell.api.material
        import ifcopenshell.api.pset
        import ifcopenshell.api.root
        import ifcopenshell.api.structural
        import ifcopenshell.util.representation

        self.api = ifcopenshell.api
        self.f = f
        self.model = model
        parent = ifcopenshell.util.representation.get_context(f, "Model")
        if parent is None:
            parent = ifcopenshell.api.context.add_context(f, context_type="Model")
        self.context = ifcopenshell.util.representation.get_context(f, "Model", "Reference", "GRAPH_VIEW") or \
            ifcopenshell.api.context.add_context(
                f, context_type="Model", context_identifier="Reference", target_view="GRAPH_VIEW", parent=parent
            )
        self.analysis = ifcopenshell.api.structural.add_structural_analysis_model(f)
        self.analysis.Name = "Analytical model"
        self.analysis.Description = f"Derived from the physical model ({model.source}) by bridgetwin"
        self.placement = f.createIfcLocalPlacement(None, f.createIfcAxis2Placement3D(f.createIfcCartesianPoint((0.0, 0.0, 0.0))))
        self.analysis.SharedPlacement = self.placement
        self.physical = {e.Tag: e for e in f.by_type("IfcElement") if e.Tag}
        self.items: list = []
        self.vertex: dict[int, object] = {}
        self.connection: dict[int, object] = {}
        self.member_entities: dict[int, object] = {}
        self.ifc_materials: dict[str, object] = {}
        self.groups: list = []
        bearing_nodes = {}
        for bearing in model.bearings:
            member = model.members[bearing.member]
            bearing_nodes[member.start] = bearing
            bearing_nodes[member.end] = bearing
        self.bearing_of_node = bearing_nodes

    def _product(self, ifc_class: str, name: str, predefined: str | None = None):
        entity = self.api.root.create_entity(self.f, ifc_class=ifc_class, predefined_type=predefined, name=name)
        entity.ObjectPlacement = self.placement
        self.items.append(entity)
        return entity

    # --- materials ----------------------------------------------------------------------------

    def materials(self) -> None:
        existing = {m.Name: m for m in self.f.by_type("IfcMaterial")}
        for name, material in sorted(self.model.materials.items()):
            entity = existing.get(name) or self.api.material.add_material(self.f, name=name)
            mechanical = {
                "YoungModulus": material.youngs_modulus, "ShearModulus": material.shear_modulus,
                "PoissonRatio": material.poisson_ratio,
            }
            mechanical = {k: v for k, v in mechanical.items() if v is not None}
            if mechanical:
                pset = self.api.pset.add_pset(self.f, product=entity, name="Pset_MaterialMechanical")
                self.api.pset.edit_pset(self.f, pset=pset, properties=mechanical)
            if material.mass_density is not None:
                pset = self.api.pset.add_pset(self.f, product=entity, name="Pset_MaterialCommon")
                self.api.pset.edit_pset(self.f, pset=pset, properties={"MassDensity": material.mass_density})
            self.ifc_materials[name] = entity

    # --- connections --------------------------------------------------------------------------

    def _vertex(self, node: int):
        if node not in self.vertex:
            point = self.f.createIfcCartesianPoint(tuple(float(v) for v in self.model.nodes[node].xyz))
            self.vertex[node] = self.f.createIfcVertexPoint(point)
        return self.vertex[node]

    def connections(self) -> None:
        model = self.model
        supports = {s.node: s for s in model.supports}
        bearing_connection = {}
        for bearing in model.bearings:
            member = model.members[bearing.member]
            connection = self._point_connection(member.end, bearing.element)
            connection.Description = f"bearing, {bearing.condition}; stands on {bearing.stands_on}"
            connection.ObjectType = bearing.condition.upper()
            tangent = np.asarray(bearing.tangent)
            connection.ConditionCoordinateSystem = self.f.createIfcAxis2Placement3D(
                self.f.createIfcCartesianPoint((0.0, 0.0, 0.0)),
                self.f.createIfcDirection((0.0, 0.0, 1.0)),
                self.f.createIfcDirection(tuple(float(v) for v in tangent)),
            )
            condition = self.api.structural.add_structural_boundary_condition(
                self.f, name=f"{bearing.element} {bearing.condition}", connection=connection
            )
            lin = self.f.createIfcLinearStiffnessMeasure
            condition.TranslationalStiffnessX = lin(bearing.longitudinal_stiffness)
            condition.TranslationalStiffnessY = lin(bearing.transverse_stiffness)
            condition.TranslationalStiffnessZ = lin(bearing.vertical_stiffness)
            for attribute in ("RotationalStiffnessX", "RotationalStiffnessY", "RotationalStiffnessZ"):
                setattr(condition, attribute, self.f.createIfcBoolean(False))
            bearing_connection[member.start] = connection
            bearing_connection[member.end] = connection
        self.connection.update(bearing_connection)
        for index, node in enumerate(model.nodes):
            if index in self.connection:
                continue
            connection = self._point_connection(index, node.name)
            support = supports.get(index)
            if support is not None:
                connection.Description = f"support: {support.element}"
                condition = self.api.structural.add_structural_boundary_condition(
                    self.f, name=f"{support.element} support", connection=connection
                )
                names = ("TranslationalStiffnessX", "TranslationalStiffnessY", "TranslationalStiffnessZ",
                         "RotationalStiffnessX", "RotationalStiffnessY", "RotationalStiffnessZ")
                for attribute, fixed in zip(names, support.restraints):
                    setattr(condition, attribute, self.f.createIfcBoolean(bool(fixed)))
            self.connection[index] = connection

    def _point_connection(self, node: int, name: str):
        connection = self._product("IfcStructuralPointConnection", name)
        representation = self.api.geometry.add_topology_representation(
            self.f, context=self.context, item=self._vertex(node), representation_identifier="Reference"
        )
        self.api.geometry.assign_representation(self.f, product=connection, representation=representation)
        return connection

    # --- members ------------------------------------------------------------------------------

    def members(self) -> None:
        model = self.model
        profiles: dict[int, object] = {}
        for index, member in enumerate(model.members):
            if member.kind == "bearing":
                continue  # a bearing is its point connection
            start, end = member.start, member.end
            entity = self._product("IfcStructuralCurveMember", member.name, "RIGID_JOINED_MEMBER")
            entity.Axis = self.f.createIfcDirection(tuple(float(v) for v in self._axis(member)))
            entity.Description = {"deck": "deck member", "column": "pier member", "link": "rigid link"}[member.kind]
            edge = self.f.createIfcEdge(self._vertex(start), self._vertex(end))
            representation = self.api.geometry.add_topology_representation(
                self.f, context=self.context, item=edge, representation_identifier="Reference"
            )
            self.api.geometry.assign_representation(self.f, product=entity, representation=representation)
            if member.section not in profiles:
                profiles[member.section] = self._profile_set(member)
            self.api.material.assign_material(
                self.f, products=[entity], type="IfcMaterialProfileSet", material=profiles[member.section]
            )
            for node in (start, end):
                self.api.structural.add_structural_member_connection(
                    self.f, relating_structural_member=entity, related_structural_connection=self.connection[node]
                )
            physical = self.physical.get(member.element)
            if physical is not None and member.kind != "link":
                self.api.structural.assign_product(self.f, relating_product=entity, related_object=physical)
            self.member_entities[index] = entity
        for bearing in model.bearings:
            physical = self.physical.get(bearing.element)
            if physical is not None:
                self.api.structural.assign_product(
                    self.f, relating_product=self.connection[model.members[bearing.member].end], related_object=physical
                )

    def _axis(self, member) -> np.ndarray:
        """The member's local z, made exactly perpendicular to its line."""
        a = np.asarray(self.model.nodes[member.start].xyz)
        b = np.asarray(self.model.nodes[member.end].xyz)
        x = (b - a) / np.linalg.norm(b - a)
        z = np.asarray(member.z_axis, dtype=float)
        z = z - np.dot(z, x) * x
        if np.linalg.norm(z) < 1e-6:
            z = np.array([1.0, 0.0, 0.0]) - x[0] * x
        return z / np.linalg.norm(z)

    def _profile_set(self, member):
        f = self.f
        section = self.model.sections[member.section]
        name = f"{member.kind} section {member.section + 1}"
        if len(section.outline) >= 4:
            centre = np.asarray(section.centroid)
            outer = self._curve(section.outline - centre)
            if section.holes:
                profile = f.createIfcArbitraryProfileDefWithVoids(
                    "AREA", name, outer, [self._curve(h - centre) for h in section.holes]
                )
            else:
                profile = f.createIfcArbitraryClosedProfileDef("AREA", name, outer)
        else:
            size = max(float(np.sqrt(section.area)), 0.01)
            profile = f.createIfcRectangleProfileDef("AREA", name, None, size, size)
        # the outline is drawn about the centroid, which the member line passes through
        pset = self.api.pset.add_pset(f, product=profile, name="Pset_ProfileMechanical")
        self.api.pset.edit_pset(f, pset=pset, properties={
            "CrossSectionArea": section.area, "MomentOfInertiaY": section.iy, "MomentOfInertiaZ": section.iz,
            "TorsionalConstantX": section.j, "CentreOfGravityInX": 0.0, "CentreOfGravityInY": 0.0,
        })
        if len(section.outline) >= 4:
            where = "offset and height from the bridge axis" if member.kind == "deck" else "plan x and y"
            pset = self.api.pset.add_pset(f, product=profile, name="BridgeTwin_SectionCut")
            self.api.pset.edit_pset(f, pset=pset, properties={
                "CentroidU": float(section.centroid[0]), "CentroidV": float(section.centroid[1]),
                "Frame": f"centroid in the cut plane: {where}, metres",
                "Width": section.width, "Depth": section.depth,
            })
        profile_set = self.api.material.add_material_set(f, name=name, set_type="IfcMaterialProfileSet")
        self.api.material.add_profile(
            f, profile_set=profile_set, material=self.ifc_materials.get(member.material), profile=profile, name=name
        )
        return profile_set

    def _curve(self, ring: np.ndarray):
        points = [self.f.createIfcCartesianPoint((float(u), float(v))) for u, v in ring[:-1]]
        return self.f.createIfcPolyline(points + [points[0]])

    # --- loads and results --------------------------------------------------------------------

    def loads(self, cases) -> None:
        f = self.f
        for name, case in cases.items():
            permanent = not name.startswith("LM1")
            group = self.api.structural.add_structural_load_case(
                f, name=name,
                action_type="PERMANENT_G" if permanent else "VARIABLE_Q",
                action_source="DEAD_LOAD_G" if permanent else "TRANSPORT",
            )
            activities = []
            per_member: dict[int, float] = {}
            for member, w in case.line:
                per_member[member] = per_member.get(member, 0.0) + w
            for member, w in sorted(per_member.items()):
                target = self.member_entities.get(member)
                if target is None:
                    continue
                load = self.api.structural.add_structural_load(f, name=f"{name} {w / 1e3:.2f} kN/m", ifc_class="IfcStructuralLoadLinearForce")
                load.LinearForceZ = -float(w)
                action = self.api.structural.add_structural_activity(
                    f, applied_load=load, structural_member=target, ifc_class="IfcStructuralCurveAction", predefined_type="CONST"
                )
                action.ProjectedOrTrue = "TRUE_LENGTH"
                action.ObjectPlacement = self.placement
                activities.append(action)
            for member, x, p in case.points:
                activities.append(self._point_action(name, member, x, p))
            for node, p in case.nodes:
                load = self.api.structural.add_structural_load(f, name=f"{name} {p / 1e3:.1f} kN", ifc_class="IfcStructuralLoadSingleForce")
                load.ForceZ = -float(p)
                action = self.api.structural.add_structural_activity(
                    f, applied_load=load, structural_member=self.connection[node], ifc_class="IfcStructuralPointAction"
                )
                action.ObjectPlacement = self.placement
                activities.append(action)
            if activities:
                self.api.group.assign_group(f, products=activities, group=group)
            self.groups.append(group)

    def _point_action(self, name: str, member: int, x: float, p: float):
        f = self.f
        m = self.model.members[member]
        a, b = np.asarray(self.model.nodes[m.start].xyz), np.asarray(self.model.nodes[m.end].xyz)
        where = a + (b - a) * (x / max(np.linalg.norm(b - a), 1e-9))
        load = self.api.structural.add_structural_load(f, name=f"{name} axle {p / 1e3:.0f} kN", ifc_class="IfcStructuralLoadSingleForce")
        load.ForceZ = -float(p)
        action = self.api.structural.add_structural_activity(
            f, applied_load=load, structural_member=self.member_entities[member], ifc_class="IfcStructuralPointAction"
        )
        action.ObjectPlacement = self.placement
        vertex = f.createIfcVertexPoint(f.createIfcCartesianPoint(tuple(float(v) for v in where)))
        representation = self.api.geometry.add_topology_representation(
            f, context=self.context, item=vertex, representation_identifier="Reference"
        )
        self.api.geometry.assign_representation(f, product=action, representation=representation)
        return action

    def results(self, results) -> None:
        """Support reactions of each combination as an IfcStructuralResultGroup."""
        f = self.f
        by_name = {g.Name: g for g in self.groups}
        for combo, result in results.combos.items():
            combination = self.api.root.create_entity(f, ifc_class="IfcStructuralLoadGroup", predefined_type="LOAD_COMBINATION", name=combo)
            combination.ActionType = "NOTDEFINED"
            combination.ActionSource = "NOTDEFINED"
            for case, factor in results.factors.get(combo, {}).items():
                if case in by_name:
                    # a factor of 1 is a plain assignment (buildingSMART's rule GRP000 reads no subtype)
                    kind = "IfcRelAssignsToGroup" if factor == 1.0 else "IfcRelAssignsToGroupByFactor"
                    rel = self.api.root.create_entity(f, ifc_class=kind)
                    rel.RelatedObjects = [by_name[case]]
                    rel.RelatingGroup = combination
                    if kind.endswith("ByFactor"):
                        rel.Factor = float(factor)
            group = self.api.root.create_entity(f, ifc_class="IfcStructuralResultGroup", name=f"{combo} results")
            group.TheoryType = "FIRST_ORDER_THEORY"
            group.ResultForLoadGroup = combination
            group.IsLinear = True
            reactions = []
            for k, values in result.reactions.items():
                support = self.model.supports[k]
                load = self.api.structural.add_structural_load(f, name=f"{combo} reaction", ifc_class="IfcStructuralLoadSingleForce")
                load.ForceX, load.ForceY, load.ForceZ = (float(v) for v in values[:3])
                load.MomentX, load.MomentY, load.MomentZ = (float(v) for v in values[3:])
                reaction = self.api.structural.add_structural_activity(
                    f, applied_load=load, structural_member=self.connection[support.node], ifc_class="IfcStructuralPointReaction",
                )
                reaction.ObjectPlacement = self.placement
                reactions.append(reaction)
            if reactions:
                self.api.group.assign_group(f, products=reactions, group=group)
            self.groups.append(combination)
            self.analysis.HasResults = list(self.analysis.HasResults or []) + [group]

    def group(self) -> None:
        self.api.structural.assign_structural_analysis_model(
            self.f, products=self.items, structural_analysis_model=self.analysis
        )
        self.analysis.LoadedBy = self.groups
