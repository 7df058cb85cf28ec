import numpy as np
import pytest

from bridgetwin.axis.read import read_alignment
from bridgetwin.core.errors import AxisError, InputFileError


def write_ifc_alignment(path, points):
    import ifcopenshell

    model = ifcopenshell.file(schema="IFC4X3_ADD2")
    model.createIfcProject(ifcopenshell.guid.new(), Name="bridge")
    context = model.createIfcGeometricRepresentationContext(
        None, "Model", 3, 1e-5, model.createIfcAxis2Placement3D(model.createIfcCartesianPoint((0.0, 0.0, 0.0))), None
    )
    curve = model.createIfcPolyline([model.createIfcCartesianPoint(tuple(map(float, p))) for p in points])
    shape = model.createIfcShapeRepresentation(context, "Axis", "Curve3D", [curve])
    model.createIfcAlignment(
        ifcopenshell.guid.new(), Name="axis", Representation=model.createIfcProductDefinitionShape(None, None, [shape])
    )
    model.write(str(path))


def test_an_ifc_alignment_polyline_is_read_as_the_axis(tmp_path):
    points = np.array([[0.0, 0.0, 10.0], [50.0, 5.0, 10.5], [100.0, 20.0, 11.0]])
    write_ifc_alignment(tmp_path / "axis.ifc", points)
    np.testing.assert_allclose(read_alignment(tmp_path / "axis.ifc").points, points)


def test_a_csv_axis_is_read_and_an_unknown_type_is_refused(tmp_path):
    (tmp_path / "axis.csv").write_text("x,y,z\n0,0,1\n10,0,1\n")
    assert read_alignment(tmp_path / "axis.csv").length == pytest.approx(10.0)
    with pytest.raises(InputFileError, match="unknown axis file type"):
        read_alignment(tmp_path / "axis.dxf")


def test_an_ifc_file_without_alignment_is_refused(tmp_path):
    import ifcopenshell

    model = ifcopenshell.file(schema="IFC4X3_ADD2")
    model.createIfcProject(ifcopenshell.guid.new(), Name="bridge")
    model.write(str(tmp_path / "empty.ifc"))
    with pytest.raises(AxisError, match="no IfcAlignment"):
        read_alignment(tmp_path / "empty.ifc")
