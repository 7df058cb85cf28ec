"""A small IFC 4.3 file whose IfcAlignment is a 3D polyline, and ways to break it, for the
axis reader fuzz tests (and bench/fuzz_readers.py). Written as STEP text, so every run
fuzzes the same bytes."""

from __future__ import annotations

from pathlib import Path

AXIS_IFC = """ISO-10303-21;
HEADER;
FILE_DESCRIPTION(('ViewDefinition [CoordinationView]'),'2;1');
FILE_NAME('axis.ifc','2026-12-17T00:00:00',(''),(''),'bridgetwin','bridgetwin','');
FILE_SCHEMA(('IFC4X3_ADD2'));
ENDSEC;
DATA;
#1=IFCPROJECT('2e5JPgn399Qg80B_fd7Riw',$,'bridge',$,$,$,$,$,$);
#2=IFCCARTESIANPOINT((0.,0.,0.));
#3=IFCAXIS2PLACEMENT3D(#2,$,$);
#4=IFCGEOMETRICREPRESENTATIONCONTEXT($,'Model',3,1.E-05,#3,$);
#5=IFCCARTESIANPOINT((0.,0.,10.));
#6=IFCCARTESIANPOINT((30.,2.,10.3));
#7=IFCCARTESIANPOINT((60.,6.,10.6));
#8=IFCCARTESIANPOINT((90.,12.,10.9));
#9=IFCPOLYLINE((#5,#6,#7,#8));
#10=IFCSHAPEREPRESENTATION(#4,'Axis','Curve3D',(#9));
#11=IFCPRODUCTDEFINITIONSHAPE($,$,(#10));
#12=IFCALIGNMENT('3ZR74tM5H94BG3S8_ZXlI9',$,'axis',$,$,$,#11,$);
ENDSEC;
END-ISO-10303-21;
"""
AXIS_POINTS = [(0.0, 0.0, 10.0), (30.0, 2.0, 10.3), (60.0, 6.0, 10.6), (90.0, 12.0, 10.9)]

#: (line start, replacement line) pairs that break the sample's alignment in one way each
AXIS_BREAKS = [
    ("#6=", "#6=IFCCARTESIANPOINT((30.));"),
    ("#6=", "#6=IFCCARTESIANPOINT((30.,'a',10.3));"),
    ("#6=", "#6=IFCCARTESIANPOINT((1.E400,2.,10.3));"),
    ("#6=", "#6=IFCCARTESIANPOINT($);"),
    ("#9=", "#9=IFCPOLYLINE($);"),
    ("#9=", "#9=IFCPOLYLINE((#5,#1));"),
    ("#9=", "#9=IFCPOLYLINE((#5));"),
    ("#9=", "#9=IFCPOLYLINE((#5,#5));"),
    ("#9=", "#9=IFCINDEXEDPOLYCURVE(#13,$,$);\n#13=IFCCARTESIANPOINTLIST3D(((0.,0.,1.),(1.,1.)),$);"),
    ("#9=", "#9=IFCINDEXEDPOLYCURVE($,$,$);"),
    ("#9=", "#9=IFCCOMPOSITECURVE($,.F.);"),
    ("#10=", "#10=IFCSHAPEREPRESENTATION(#4,'Axis','Curve3D',$);"),
    ("#10=", "#10=IFCSHAPEREPRESENTATION(#4,'Axis','Curve3D',(#5));"),
    ("#11=", "#11=IFCPRODUCTDEFINITIONSHAPE($,$,$);"),
    ("#11=", "#11=IFCPRODUCTDEFINITIONSHAPE($,$,(#9));"),
    ("#12=", "#12=IFCALIGNMENT('3ZR74tM5H94BG3S8_ZXlI9',$,'axis',$,$,$,#9,$);"),
    ("#12=", "#12=IFCALIGNMENT('3ZR74tM5H94BG3S8_ZXlI9',$,'axis',$,$,$,$,$);"),
    ("#12=", "#12=IFCALIGNMENT('3ZR74tM5H94BG3S8_ZXlI9',$,'axis',$,$,$,#99,$);"),
    ("FILE_SCHEMA", "FILE_SCHEMA(('IFC2X3'));"),
    ("FILE_SCHEMA", "FILE_SCHEMA(('NOT_A_SCHEMA'));"),
    ("DATA;", "DATA;\n#0=;"),
]


def write_axis_sample(path: Path, brk: tuple[str, str] | None = None) -> Path:
    """The IFC 4.3 sample whose IfcAlignment is the 3D polyline :data:`AXIS_POINTS`, with
    one of :data:`AXIS_BREAKS` applied when given."""
    lines = AXIS_IFC.split("\n")
    if brk is not None:
        lines = [brk[1] if line.startswith(brk[0]) else line for line in lines]
    path.write_text("\n".join(lines))
    return path
