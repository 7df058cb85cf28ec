import json

import numpy as np

from bridgetwin.report import Figure, Report, Table, write_report
from bridgetwin.report.figures import plan_figure, timing_figure


def test_report_html_holds_tables_and_inline_figures_and_json_holds_the_data(tmp_path, rng):
    xyz = rng.uniform(0, 100, (500, 3)) + [2.6e6, 1.2e6, 400]
    axis = np.column_stack([np.linspace(0, 100, 20), np.full(20, 50), np.full(20, 10)]) + [2.6e6, 1.2e6, 400]
    report = Report(
        title="Bridge demo",
        facts={"points": 500},
        tables=[Table("Time per step", ["step", "seconds"], [["segment", 1.5], ["mesh", 2.25]])],
        figures=[Figure("Plan", plan_figure(xyz, axis, xyz.min(axis=0))), Figure("Timing", timing_figure([("a", 1.0)]))],
        data={"success_rate": 0.995},
    )
    html_path, json_path = write_report(report, tmp_path / "report.html")
    text = html_path.read_text()
    assert "<td>segment</td><td>1.5</td>" in text
    assert text.count("data:image/png;base64,") == 2
    data = json.loads(json_path.read_text())
    assert data["data"]["success_rate"] == 0.995
    assert data["tables"][0]["rows"][1] == ["mesh", 2.25]
