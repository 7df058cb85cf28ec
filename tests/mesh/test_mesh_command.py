import json
import subprocess
import sys

import numpy as np
import pytest
import trimesh

from bridgetwin.core.types import PointCloud
from bridgetwin.io.registry import write_cloud

from mesh_shapes import scan_points


def run(*args):
    code = "from bridgetwin.cli import main; main()"
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True)


@pytest.fixture
def labeled(tmp_path, rng):
    box = trimesh.creation.box((3.0, 1.0, 2.0))
    points = scan_points(box, 15000, 0.003, rng) + [2_600_000.0, 1_200_000.0, 450.0]
    three = np.array([[2_600_010.0, 1_200_000.0, 450.0], [2_600_010.5, 1_200_000.0, 450.0], [2_600_010.0, 1_200_000.5, 450.0]])
    xyz = np.vstack([points, three])
    label = np.concatenate([np.full(len(points), 2), np.full(3, 3)]).astype(np.uint8)
    instance = np.ones(len(xyz), np.int32)
    path = tmp_path / "labeled.laz"
    write_cloud(PointCloud(xyz, label=label, instance=instance), path)
    return path, box.volume


def test_mesh_and_evaluate_mesh_write_a_folder_and_a_json_table(tmp_path, labeled):
    path, volume = labeled
    out = tmp_path / "meshes"
    partial = run("mesh", str(path), "-o", str(out), "--method", "partition")
    assert partial.returncode == 3 and "1 of 2 instances failed" in partial.stderr
    done = run("mesh", str(path), "-o", str(out), "--method", "partition", "--allow-partial")
    assert done.returncode == 0, done.stderr
    index = json.loads((out / "meshes.json").read_text())
    by_name = {f"{r['class']}_{r['instance']}": r for r in index}
    assert by_name["pier_1"]["status"] == "ok" and (out / "pier_1.ply").is_file()
    assert by_name["bearing_1"]["status"] == "failed" and "only 3 point" in by_name["bearing_1"]["error"]
    table = run("evaluate", "mesh", str(out), "--points", str(path), "--json")
    assert table.returncode == 0, table.stderr
    rows = {f"{r['class']}_{r['instance']}": r for r in json.loads(table.stdout)}
    assert rows["pier_1"]["watertight"] and rows["pier_1"]["mean_deviation"] < 0.01
    assert rows["pier_1"]["volume"] == pytest.approx(volume, rel=0.03)
    assert rows["pier_1"]["true_volume"] is None
    assert rows["bearing_1"]["watertight"] is False and rows["bearing_1"]["error"]


def test_bad_input_exits_with_code_2_and_one_line(tmp_path, labeled):
    missing = run("mesh", str(tmp_path / "nothing.laz"), "-o", str(tmp_path / "m"))
    assert missing.returncode == 2 and len(missing.stderr.strip().splitlines()) == 1
    method = run("mesh", str(labeled[0]), "-o", str(tmp_path / "m"), "--method", "marching")
    assert method.returncode == 2 and "unknown method" in method.stderr
    cells = run("mesh", str(labeled[0]), "-o", str(tmp_path / "m"), "--cells", "2,x,1")
    assert cells.returncode == 2 and "partition.cells" in cells.stderr
    assert not (tmp_path / "m" / "meshes.json").exists()
