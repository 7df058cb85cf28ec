"""A labeled cloud written by bridgetwin opens in CloudCompare (2.11, Debian's package,
run headless from its command line) with its classes, instances, colours and intensity.

CloudCompare 2.11 as Debian builds it reads PLY, not LAS/LAZ or E57 (no libLAS, PDAL or
E57 plugin), so PLY is the format to hand a labeled cloud to it. It has no notion of
class names for a scalar field: the names reach it as the ``bridgetwin_classes`` header
comment, which it prints in its console when it opens the file.
"""

import json
import os
import shutil
import subprocess

import numpy as np
import pytest

from bridgetwin.core.types import PointCloud
from bridgetwin.io import write_cloud

CLOUDCOMPARE = shutil.which("CloudCompare")
pytestmark = pytest.mark.skipif(
    CLOUDCOMPARE is None, reason="CloudCompare is not installed (scripts/bootstrap installs Debian's cloudcompare)"
)
CLASSES = {0: "unlabeled", 1: "box_girder", 2: "pier", 3: "bearing", 7: "pavement"}


def open_in_cloudcompare(path, out):
    """Open ``path`` in CloudCompare without a display and save what it loaded as ASCII
    with a header line; returns its console log and the (header, rows) it saved."""
    env = {**os.environ, "QT_QPA_PLATFORM": "offscreen"}
    done = subprocess.run(
        [CLOUDCOMPARE, "-SILENT", "-AUTO_SAVE", "OFF", "-O", "-GLOBAL_SHIFT", "AUTO", str(path),
         "-C_EXPORT_FMT", "ASC", "-ADD_HEADER", "-PREC", "6", "-SAVE_CLOUDS", "FILE", str(out)],
        env=env, capture_output=True, text=True, cwd=out.parent,
    )
    log = done.stdout + done.stderr
    assert out.is_file(), log
    lines = out.read_text().splitlines()
    return log, lines[0].lstrip("/").split(), np.loadtxt(lines[1:], ndmin=2)


def test_a_labeled_ply_opens_in_cloudcompare_with_classes_instances_colour_and_intensity(tmp_path, rng):
    n = 500
    cloud = PointCloud(
        rng.uniform(0, 30, (n, 3)) + [2_600_000.0, 1_200_000.0, 400.0],
        intensity=rng.integers(0, 65536, n), rgb=rng.integers(0, 256, (n, 3)) * 257,
        label=rng.choice(list(CLASSES), n), instance=rng.integers(0, 4, n), classes=CLASSES, crs="EPSG:2056",
    )
    path = write_cloud(cloud, tmp_path / "labeled.ply")
    log, header, rows = open_in_cloudcompare(path, tmp_path / "seen.asc")
    column = {name: rows[:, i] for i, name in enumerate(header)}
    assert {"Classification", "instance", "intensity", "R", "G", "B"} <= set(column), header
    np.testing.assert_allclose(np.column_stack([column["X"], column["Y"], column["Z"]]), cloud.xyz, atol=1e-3)
    np.testing.assert_array_equal(column["Classification"], cloud.label)
    np.testing.assert_array_equal(column["instance"], cloud.instance)
    np.testing.assert_array_equal(column["intensity"], cloud.intensity)
    np.testing.assert_array_equal(np.column_stack([column["R"], column["G"], column["B"]]), cloud.rgb // 257)
    table = next(line for line in log.splitlines() if "[PLY][Comment] bridgetwin_classes" in line)
    assert json.loads(table.split("bridgetwin_classes", 1)[1]) == {str(k): v for k, v in CLASSES.items()}
