"""Segmentation against ground truth: the paper's Table 1, per-class IoU and instances.

Definitions (points are compared one to one; classes by name, so the two clouds may
number their classes differently):

- A **section** is one cross-section slice of the segmentation; it is *processed* when it
  holds at least one point.
- A **class check** (the paper's "matching operation") is one searched class judged in
  one processed section (the templates of one class are looked for together). The
  searched classes are those of the templates. It is not a template search: the segment
  stage's ``operations`` count (section image, template side) pairs searched.
- Class ``c`` is **present** in section ``k`` when at least ``min_points`` truth points
  of ``c`` lie in ``k``; it is **found** when at least ``min_points`` points of ``k`` are
  labeled ``c``; the finding is **right** when at least ``min_precision`` of those points
  are truly ``c``.
- **TP**: present, found and right. **TN**: not present and not found. **FP**: found but
  not present, or found and present but not right (the wrong element or place was
  matched). **FN**: present but not found.
- **Success rate** = (TP + TN) / operations; failure = (FP + FN) / operations.
- **IoU** of class ``c`` = |labeled c and truly c| / |labeled c or truly c| over all
  points; **mIoU** = mean IoU over the searched classes. A class that neither the truth
  nor the labels hold ``min_points`` times (the two together) has no IoU and is not in
  the mean: a template of an approach slab buried under the road, with one true point
  and none labeled, counted as 0 (and with no true point as 1).
- **Instances** of class ``c``: found = distinct instance numbers > 0 among points
  labeled ``c``; true = distinct truth instances of ``c`` with at least ``min_points``
  points.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from bridgetwin.core.errors import ParameterError


@dataclass(frozen=True)
class SegmentationEvalConfig:
    """min_points : points of a class in a section for it to count as present / found, and
    points of a truth instance for it to count; min_precision : share of truly-right
    points for a finding to be right."""

    min_points: int = 20
    min_precision: float = 0.5


@dataclass(frozen=True)
class SegmentationReport:
    """Table 1, IoU and instance counts; fractions are 0-1."""

    sections: int
    operations: int
    tp: int
    tn: int
    fp: int
    fn: int
    success_rate: float
    iou: dict[str, float]
    miou: float
    instances: dict[str, list[int]]
    per_class: dict[str, dict[str, int]]

    def to_dict(self) -> dict:
        out = asdict(self)
        out["success"] = self.tp + self.tn
        out["failure"] = self.fp + self.fn
        return out


def _by_name(label: np.ndarray, classes: dict[int, str], names: list[str]) -> np.ndarray:
    """(N,) int32 index into ``names`` of each point's class, -1 when not in ``names``."""
    lookup = np.full(256, -1, dtype=np.int32)
    for key, name in classes.items():
        if name in names and 0 <= int(key) < 256:
            lookup[int(key)] = names.index(name)
    return lookup[label.astype(np.int64)]


def evaluate_segmentation(
    section: np.ndarray,
    label: np.ndarray,
    classes: dict[int, str],
    instance: np.ndarray | None,
    true_label: np.ndarray,
    true_classes: dict[int, str],
    true_instance: np.ndarray | None,
    searched: list[str],
    config: SegmentationEvalConfig = SegmentationEvalConfig(),
) -> SegmentationReport:
    """Compare a labeled cloud with the truth, point by point.

    section : (N,) int, cross-section of each point (>= 0)
    label, true_label : (N,) uint8 class ids in ``classes`` / ``true_classes``
    instance, true_instance : (N,) int32 instance numbers or None
    searched : class names the segmentation looked for
    """
    n = len(label)
    if len(true_label) != n or len(section) != n:
        raise ParameterError(
            f"evaluate segmentation: {n} labeled points but {len(true_label)} truth points; "
            "compare the segmentation output with the cloud it was made from"
        )
    names = sorted(set(searched))
    if not names:
        raise ParameterError("evaluate segmentation: no searched classes; the matching table is empty")
    pred = _by_name(label, classes, names)
    true = _by_name(true_label, true_classes, names)
    section = np.asarray(section, dtype=np.int64)
    count = int(section.max()) + 1 if n else 0
    processed = np.bincount(section, minlength=count) > 0
    m = len(names)

    def table(codes):
        keep = codes >= 0
        return np.bincount(section[keep] * m + codes[keep], minlength=count * m).reshape(count, m)

    true_count = table(true)
    pred_count = table(pred)
    right_count = table(np.where(pred == true, pred, -1))
    present = true_count >= config.min_points
    found = pred_count >= config.min_points
    right = right_count >= config.min_precision * np.maximum(pred_count, 1)
    rows = processed[:, None]
    tp = rows & present & found & right
    tn = rows & ~present & ~found
    fp = rows & found & ~(present & right)
    fn = rows & present & ~found
    operations = int(processed.sum()) * m
    iou: dict[str, float] = {}
    per_class: dict[str, dict[str, int]] = {}
    instances: dict[str, list[int]] = {}
    for j, name in enumerate(names):
        p, t = pred == j, true == j
        union = int((p | t).sum())
        if union >= config.min_points:
            iou[name] = float((p & t).sum() / union)
        per_class[name] = {
            "tp": int(tp[:, j].sum()), "tn": int(tn[:, j].sum()),
            "fp": int(fp[:, j].sum()), "fn": int(fn[:, j].sum()),
        }
        found_instances = 0 if instance is None else len(np.unique(instance[p & (instance > 0)]))
        true_instances = 0
        if true_instance is not None and t.any():
            _, sizes = np.unique(true_instance[t & (true_instance > 0)], return_counts=True)
            true_instances = int((sizes >= config.min_points).sum())
        instances[name] = [int(found_instances), true_instances]
    total_tp, total_tn = int(tp.sum()), int(tn.sum())
    total_fp, total_fn = int(fp.sum()), int(fn.sum())
    return SegmentationReport(
        sections=int(processed.sum()),
        operations=operations,
        tp=total_tp,
        tn=total_tn,
        fp=total_fp,
        fn=total_fn,
        success_rate=(total_tp + total_tn) / operations if operations else 0.0,
        iou=iou,
        miou=float(np.mean(list(iou.values()))) if iou else 0.0,
        instances=instances,
        per_class=per_class,
    )


def format_report(report: SegmentationReport) -> str:
    """Table 1, IoU and instances as plain text lines."""
    ops = max(report.operations, 1)
    lines = [
        f"Cross-sections processed          {report.sections}",
        f"Class checks (sections x classes) {report.operations}",
        f"Success (true positives + neg.)   {report.tp + report.tn} ({100 * (report.tp + report.tn) / ops:.1f}%)",
        f"Failure (false positives + neg.)  {report.fp + report.fn} ({100 * (report.fp + report.fn) / ops:.1f}%)",
        f"  TP {report.tp}  TN {report.tn}  FP {report.fp}  FN {report.fn}",
        "",
        f"{'class':<16}{'IoU':>7}{'found':>7}{'true':>7}",
    ]
    for name, value in report.iou.items():
        found, true = report.instances[name]
        lines.append(f"{name:<16}{value:>7.3f}{found:>7}{true:>7}")
    lines.append(f"{'mIoU':<16}{report.miou:>7.3f}")
    return "\n".join(lines)


def evaluate_files(labeled_path, truth_path, config: SegmentationEvalConfig = SegmentationEvalConfig()) -> SegmentationReport:
    """Evaluate ``labeled.laz`` of a segment output folder (its ``matching.json`` and
    ``axis.csv`` give the sections and searched classes) against a truth cloud with the
    same points in the same order (e.g. the synthetic scan)."""
    import json
    from pathlib import Path

    from bridgetwin.axis.frame import axis_frame
    from bridgetwin.core.errors import InputFileError
    from bridgetwin.io import read_cloud
    from bridgetwin.segment.folder import SegmentOutput
    from bridgetwin.segment.sections import SectionSkew

    labeled_path, truth_path = Path(labeled_path), Path(truth_path)
    output = SegmentOutput(labeled_path.parent)
    matching_path = output.matching
    if not matching_path.is_file():
        raise InputFileError(
            f"{matching_path}: not found; evaluate the labeled.laz of a `bridgetwin segment` output folder"
        )
    try:
        matching = json.loads(matching_path.read_text())
        sections = matching["cross_sections"]
        searched = list(matching["classes"])
        skew = SectionSkew.from_record((sections or {}).get("skew"))
    except (json.JSONDecodeError, KeyError, TypeError, ValueError, AttributeError) as error:
        raise InputFileError(f"{matching_path}: broken matching table ({error}); re-run `bridgetwin segment`") from None
    if not sections:
        raise InputFileError(f"{matching_path}: no cross-sections were matched; nothing to evaluate")
    labeled = read_cloud(labeled_path)
    truth = read_cloud(truth_path)
    if truth.label is None:
        raise InputFileError(f"{truth_path}: has no class labels to compare with")
    if labeled.label is None:
        raise InputFileError(f"{labeled_path}: has no class labels; run `bridgetwin segment` first")
    if len(labeled) != len(truth):
        raise ParameterError(
            f"{truth_path}: {len(truth)} points but {labeled_path} has {len(labeled)}; "
            "give the cloud that was segmented"
        )
    frame = axis_frame(output.read_axis())
    s = skew.shear(frame.to_sth(labeled.xyz))[:, 0]
    section = np.clip(
        np.floor((s - sections["start"]) / sections["thickness"]).astype(np.int64), 0, sections["count"] - 1
    )
    return evaluate_segmentation(
        section, labeled.label, labeled.classes, labeled.instance,
        truth.label, truth.classes, truth.instance, searched + bridge_classes_of(truth, config), config,
    )


def bridge_classes_of(truth, config: SegmentationEvalConfig = SegmentationEvalConfig()) -> list[str]:
    """The classes of the truth cloud with at least ``min_points`` points that are part of
    the bridge: a class with no template still counts (IoU 0: its points are what the
    user does not get); classes the ontology marks as no part of the bridge (ground,
    vegetation) count only when they were searched."""
    from bridgetwin.model.ontology import load_ontology

    ontology = load_ontology()
    counts = np.bincount(truth.label.astype(np.int64), minlength=256)
    names = []
    for key, name in truth.classes.items():
        if int(key) == 0 or counts[int(key)] < config.min_points:
            continue
        if ontology.has_element(name) and not ontology.element(name).structural:
            continue
        names.append(name)
    return names
