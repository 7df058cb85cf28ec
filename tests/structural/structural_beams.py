"""Analytical models of textbook beams, built directly (no meshes), for closed-form checks."""

from __future__ import annotations

import numpy as np

from bridgetwin.core.types import Alignment
from bridgetwin.model.ontology import StructuralMaterial
from bridgetwin.structural.objects import AnalyticalModel, LineLoad, Member, Node, Support
from bridgetwin.structural.sections import SectionProperties

E = 3.0e10
MATERIAL = StructuralMaterial("C30/37", E, E / 2.4, 0.2, 2500.0)
PIN = (True, True, True, True, False, False)
ROLLER = (False, True, True, True, False, False)
CLAMP = (True,) * 6


def rectangle(b: float = 1.0, h: float = 2.0) -> SectionProperties:
    return SectionProperties(b * h, b * h**3 / 12, h * b**3 / 12, 0.229 * h * b**3, (0.0, 0.0), b, h, np.zeros((0, 2)))


def beam(length_per_span: list[float], supports: list[tuple[bool, ...]], q: float, segments: int = 8,
         section: SectionProperties | None = None) -> AnalyticalModel:
    """A straight beam along x on supports at the span ends; ``supports`` gives the
    restraints of each support (len = spans + 1, None for a free end); uniform load q N/m."""
    section = section or rectangle()
    ends = np.concatenate([[0.0], np.cumsum(length_per_span)])
    stations = np.unique(np.concatenate([np.linspace(a, b, segments + 1) for a, b in zip(ends[:-1], ends[1:])]))
    nodes = tuple(Node(f"beam@{s:.2f}", (float(s), 0.0, 0.0), "beam") for s in stations)
    members = tuple(
        Member(f"beam/{k + 1}", "beam", "deck", k, k + 1, 0, MATERIAL.name, (0.0, 0.0, 1.0), (float(a), float(b)))
        for k, (a, b) in enumerate(zip(stations[:-1], stations[1:]))
    )
    node_of = {round(float(s), 9): k for k, s in enumerate(stations)}
    sup = tuple(
        Support(node_of[round(float(s), 9)], f"support_{k + 1}", r)
        for k, (s, r) in enumerate(zip(ends, supports)) if r is not None
    )
    loads = tuple(LineLoad(k, q, "self-weight", "beam") for k in range(len(members)))
    return AnalyticalModel(
        nodes=nodes, members=members, sections=(section,), materials={MATERIAL.name: MATERIAL},
        supports=sup, bearings=(), line_loads=loads, point_loads=(), deck_members=tuple(range(len(members))),
        support_stations=np.array([s for s, r in zip(ends, supports) if r is not None]), carriageway=10.0,
        alignment=Alignment(np.array([[0.0, 0, 0], [ends[-1], 0, 0]])), source="test beam",
    )
