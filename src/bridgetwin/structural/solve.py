"""The analytical model computed with PyNiteFEA: linear static 3D frame analysis.

PyNite takes the global Y axis as vertical, so model coordinates (x, y, z up) enter it as
(x, z, -y); forces and displacements come back in model coordinates.

Before any result is trusted, the free part of the stiffness matrix is checked for
zero-energy modes: a mechanism (a deck that can slide off its bearings, a member hanging
free) is reported by the elements that move, not as a solver traceback.

Example::

    cases = permanent_cases(model) | traffic_cases(model, TrafficOptions())
    results = solve(model, cases, {"DL": {"self-weight": 1.0, "superimposed": 1.0}})
    results.combos["DL"].reaction_sum
"""

from __future__ import annotations

import contextlib
import io
import warnings
from dataclasses import dataclass, field

import numpy as np

from bridgetwin.core.errors import StructuralError
from bridgetwin.structural.config import TrafficOptions
from bridgetwin.structural.objects import AnalyticalModel

#: model (x, y, z) -> PyNite (X, Y, Z): a rotation about x that makes z the vertical Y
TO_FE = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
MECHANISM_RATIO = 1e-11  # smallest / largest stiffness eigenvalue below this = mechanism


@dataclass(frozen=True)
class LoadCase:
    """Vertical loads, downward positive (N, N/m).

    line : (member, w) uniform over the whole member
    points : (member, x along the member in m, P)
    nodes : (node, P)
    """

    name: str
    line: tuple[tuple[int, float], ...] = ()
    points: tuple[tuple[int, float, float], ...] = ()
    nodes: tuple[tuple[int, float], ...] = ()

    def total(self, model: AnalyticalModel) -> float:
        return float(
            sum(w * model.length(m) for m, w in self.line) + sum(p for _, _, p in self.points) + sum(p for _, p in self.nodes)
        )


@dataclass
class ComboResult:
    """Results of one load combination, model coordinates, SI units.

    reactions : support index -> (6,) FX FY FZ MX MY MZ
    displacements : (N, 3) node translations
    deck_station, deck_moment, deck_shear, deck_deflection : along the deck (K,) arrays;
        moment sagging positive (N m), shear (N), deflection upward positive (m)
    column_axial : element -> axial force at the foot, compression positive (N)
    total_load : applied vertical load, N; reaction_sum : sum of vertical reactions, N
    """

    reactions: dict[int, np.ndarray]
    displacements: np.ndarray
    deck_station: np.ndarray
    deck_moment: np.ndarray
    deck_shear: np.ndarray
    deck_deflection: np.ndarray
    column_axial: dict[str, float]
    total_load: float
    reaction_sum: float

    @property
    def relative_error(self) -> float:
        return abs(self.reaction_sum - self.total_load) / max(abs(self.total_load), 1e-9)


@dataclass
class Results:
    """combo name -> ComboResult; factors = the combinations' definitions."""

    combos: dict[str, ComboResult]
    factors: dict[str, dict[str, float]] = field(default_factory=dict)


def permanent_cases(model: AnalyticalModel) -> dict[str, LoadCase]:
    """The model's self-weight and superimposed dead load as load cases."""
    cases = {}
    for case in ("self-weight", "superimposed"):
        cases[case] = LoadCase(
            case,
            line=tuple((l.member, l.value) for l in model.line_loads if l.case == case),
            nodes=tuple((p.node, p.value) for p in model.point_loads if p.case == case),
        )
    return cases


def traffic_cases(model: AnalyticalModel, traffic: TrafficOptions) -> dict[str, LoadCase]:
    """EN 1991-2 LM1 placed for the largest sagging moment in each span: the UDL on the
    span and every second span from it (where the influence line of its mid-span moment
    is positive), the tandem at mid-span (the peak of that influence line)."""
    q = traffic.line_udl(model.carriageway)
    axle = traffic.tandem_axle(model.carriageway)
    lines = model.support_stations
    cases = {}
    for span in range(len(lines) - 1):
        loaded = [k for k in range(len(lines) - 1) if (k - span) % 2 == 0]
        line, points = [], []
        for index in model.deck_members:
            a, b = model.members[index].stations
            middle = 0.5 * (a + b)
            if any(lines[k] <= middle <= lines[k + 1] for k in loaded):
                line.append((index, q))
        centre = 0.5 * (lines[span] + lines[span + 1])
        for s in (centre - traffic.axle_spacing / 2, centre + traffic.axle_spacing / 2):
            member, x = _member_at(model, s)
            points.append((member, x, axle))
        name = f"LM1 span {span + 1}"
        cases[name] = LoadCase(name, line=tuple(line), points=tuple(points))
    return cases


def _member_at(model: AnalyticalModel, s: float) -> tuple[int, float]:
    for index in model.deck_members:
        a, b = model.members[index].stations
        if a <= s <= b:
            return index, (s - a) / (b - a) * model.length(index)
    raise StructuralError(f"{model.source}: station {s:.2f} m is not on the deck")


def solve(model: AnalyticalModel, cases: dict[str, LoadCase], combos: dict[str, dict[str, float]]) -> Results:
    """Linear static analysis of ``model`` under the combinations ``combos`` (name ->
    {case name: factor}) of ``cases``. Raises StructuralError for a mechanism."""
    from Pynite import FEModel3D

    fe = FEModel3D()
    names = [f"N{k}" for k in range(len(model.nodes))]
    for name, node in zip(names, model.nodes):
        fe.add_node(name, *(TO_FE @ np.asarray(node.xyz)))
    for material in model.materials.values():
        e = material.youngs_modulus or 1e9
        g = material.shear_modulus or e / 2.4
        fe.add_material(material.name, e, g, material.poisson_ratio or 0.2, material.mass_density or 0.0)
    for k, member in enumerate(model.members):
        _add_member(fe, model, k, member, names)
    for support in model.supports:
        fe.def_support(names[support.node], *support.restraints)
    for case in cases.values():
        for member, w in case.line:
            fe.add_member_dist_load(f"M{member}", "FY", -w, -w, case=case.name)
        for member, x, p in case.points:
            fe.add_member_pt_load(f"M{member}", "FY", -p, x, case=case.name)
        for node, p in case.nodes:
            fe.add_node_load(names[node], "FY", -p, case=case.name)
    for name, factors in combos.items():
        fe.add_load_combo(name, {case: factor for case, factor in factors.items() if case in cases})
    failure = None
    with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()):
        warnings.simplefilter("ignore")
        try:
            fe.analyze_linear(check_stability=False, sparse=True)
        except Exception as error:  # PyNite raises bare Exceptions for singular matrices
            failure = error
    _check_mechanism(fe, model, names, failure)
    results = Results({}, dict(combos))
    for name, factors in combos.items():
        total = sum(cases[c].total(model) * f for c, f in factors.items() if c in cases)
        results.combos[name] = _collect(fe, model, names, name, total)
    return results


def _add_member(fe, model: AnalyticalModel, k: int, member, names: list[str]) -> None:
    section = model.sections[member.section]
    start = TO_FE @ np.asarray(model.nodes[member.start].xyz)
    end = TO_FE @ np.asarray(model.nodes[member.end].xyz)
    z_fe = TO_FE @ np.asarray(member.z_axis)
    pn_y, pn_z, vertical = _pynite_axes(start, end)
    # our iy resists bending in the member's local z direction, as PyNite's Iy does in its own
    if vertical:
        # PyNite's local z of a vertical member is global Z turned by `rotation` about the
        # member: (sin r, 0, cos r); turn it onto ours (a bearing's across direction)
        rotation = float(np.degrees(np.arctan2(z_fe[0], z_fe[2])))
        iy, iz = section.iy, section.iz
    else:
        rotation = 0.0
        aligned = abs(np.dot(pn_z, z_fe)) > abs(np.dot(pn_y, z_fe))
        iy, iz = (section.iy, section.iz) if aligned else (section.iz, section.iy)
    fe.add_section(f"S{k}", section.area, max(iy, 1e-12), max(iz, 1e-12), max(section.j, 1e-12))
    fe.add_member(f"M{k}", names[member.start], names[member.end], member.material, f"S{k}", rotation=rotation)
    if member.kind == "bearing":
        fe.def_releases(f"M{k}", Rxj=True, Ryj=True, Rzj=True)


def _pynite_axes(start: np.ndarray, end: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
    """PyNite's local y and z axes of a member (see Member3D.T), and whether it is vertical."""
    x = (end - start) / np.linalg.norm(end - start)
    if np.isclose(start[0], end[0]) and np.isclose(start[2], end[2]):
        return np.array([-1.0, 0, 0]) if end[1] > start[1] else np.array([1.0, 0, 0]), np.array([0, 0, 1.0]), True
    if np.isclose(start[1], end[1]):
        y = np.array([0, 1.0, 0])
        z = np.cross(x, y)
        return y, z / np.linalg.norm(z), False
    proj = np.array([end[0] - start[0], 0.0, end[2] - start[2]])
    z = np.cross(proj, x) if end[1] > start[1] else np.cross(x, proj)
    z /= np.linalg.norm(z)
    return np.cross(z, x), z, False


def _check_mechanism(fe, model: AnalyticalModel, names: list[str], failure) -> None:
    """Zero-energy modes of the free stiffness matrix -> StructuralError naming the
    elements whose nodes move in the softest mode."""
    from Pynite import Analysis

    free, _, _ = Analysis._partition_D(fe)
    combo = next(iter(fe.load_combos))
    K = fe.Ke(combo, log=False, check_stability=False, sparse=False)
    K11 = np.asarray(K)[np.ix_(free, free)]
    values, vectors = np.linalg.eigh(K11)
    ratio = values[0] / max(values[-1], 1e-300)
    if ratio > MECHANISM_RATIO and failure is None:
        return
    order = {node.ID: index for index, node in enumerate(fe.nodes.values())}
    mode = np.abs(vectors[:, 0])
    moving: dict[str, float] = {}
    for amplitude, dof in zip(mode, free):
        node = order[dof // 6]
        element = model.nodes[node].element
        moving[element] = max(moving.get(element, 0.0), amplitude)
    top = sorted(moving, key=lambda e: -moving[e])[:6]
    directions = ("along x", "along y", "vertically", "about x", "about y", "about z")
    worst = free[int(np.argmax(mode))]
    fe_dir = worst % 6
    model_dir = {0: 0, 1: 2, 2: 1, 3: 3, 4: 5, 5: 4}[fe_dir]
    raise StructuralError(
        f"{model.source}: the structure is a mechanism (unstable supports): it can move "
        f"{directions[model_dir]} without resistance; elements that move: {', '.join(top)}; "
        "restrain the bearings (a fixed bearing, a guided one per support line) or add supports"
    )


def _collect(fe, model: AnalyticalModel, names: list[str], combo: str, total: float) -> ComboResult:
    back = TO_FE.T
    displacements = np.array([
        back @ np.array([fe.nodes[n].DX[combo], fe.nodes[n].DY[combo], fe.nodes[n].DZ[combo]]) for n in names
    ])
    reactions = {}
    for k, support in enumerate(model.supports):
        node = fe.nodes[names[support.node]]
        force = back @ np.array([node.RxnFX[combo], node.RxnFY[combo], node.RxnFZ[combo]])
        moment = back @ np.array([node.RxnMX[combo], node.RxnMY[combo], node.RxnMZ[combo]])
        reactions[k] = np.concatenate([force, moment])
    stations, moments, shears, deflections = [], [], [], []
    for index in model.deck_members:
        member = fe.members[f"M{index}"]
        a, b = model.members[index].stations
        length = model.length(index)
        sign = _sagging_sign(fe, index)
        for fraction in (0.0, 0.5, 1.0):
            x = fraction * length
            stations.append(a + fraction * (b - a))
            moments.append(sign * member.moment("Mz", x, combo))
            shears.append(member.shear("Fy", x, combo))
            deflections.append(member.deflection("dy", x, combo))
    axial = {}
    for index, m in enumerate(model.members):
        if m.kind == "column":
            value = fe.members[f"M{index}"].axial(0.0, combo)
            axial[m.element] = max(axial.get(m.element, 0.0), float(value))
    reaction_sum = float(sum(r[2] for r in reactions.values()))
    return ComboResult(
        reactions=reactions, displacements=displacements,
        deck_station=np.array(stations), deck_moment=np.array(moments), deck_shear=np.array(shears),
        deck_deflection=np.array(deflections), column_axial=axial, total_load=total, reaction_sum=reaction_sum,
    )


def _sagging_sign(fe, index: int) -> float:
    """PyNite's Mz is negative for sagging when the member's local y points up."""
    member = fe.members[f"M{index}"]
    i, j = member.i_node, member.j_node
    y, _, _ = _pynite_axes(np.array([i.X, i.Y, i.Z]), np.array([j.X, j.Y, j.Z]))
    return -1.0 if y[1] >= 0 else 1.0
