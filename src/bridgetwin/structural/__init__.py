"""Structural stage: the analytical model derived from the physical one, its IFC form
(Structural Analysis View) and its calculation.

- ``objects``: physical elements -> :class:`AnalyticalModel` (members, sections, bearings,
  supports, permanent loads), decided by each class's ``bt:structuralRole``
- ``sections``: sections cut from meshes and their properties (sectionproperties)
- ``solve``: load cases (dead load, EN 1991-2 LM1) and the PyNite frame analysis
- ``ifc``: the analytical model, loads and results in an IFC file
- ``workflow``: the stage on files (``bridgetwin analyse``), :class:`StructuralOutput`
- ``handcalc``: hand models to check against
"""

from bridgetwin.structural.config import DiscretisationOptions, StructuralOptions, TrafficOptions

__all__ = ["DiscretisationOptions", "StructuralOptions", "TrafficOptions"]
