import numpy as np
import pytest

from bridgetwin.core.errors import ParameterError
from bridgetwin.evaluate.segmentation import SegmentationEvalConfig, evaluate_segmentation, format_report

TRUTH_CLASSES = {0: "unlabeled", 1: "box_girder", 2: "pier", 9: "ground"}
PRED_CLASSES = {0: "unlabeled", 5: "pier", 7: "box_girder"}  # other ids, same names


def planted(rng):
    """Ten sections of 100 points: 60 girder, 40 ground; sections 3 and 4 also 50 pier."""
    section, label, instance = [], [], []
    for k in range(10):
        section += [k] * 100
        label += [1] * 60 + [9] * 40
        instance += [1] * 60 + [0] * 40
        if k in (3, 4):
            section += [k] * 50
            label += [2] * 50
            instance += [1 if k == 3 else 2] * 50
    return np.array(section), np.array(label, np.uint8), np.array(instance, np.int32)


def to_pred(label):
    return np.select([label == 1, label == 2], [7, 5], 0).astype(np.uint8)


def test_a_perfect_labeling_scores_a_full_success_and_an_miou_of_one(rng):
    section, true, instance = planted(rng)
    report = evaluate_segmentation(
        section, to_pred(true), PRED_CLASSES, instance, true, TRUTH_CLASSES, instance, ["box_girder", "pier"]
    )
    assert report.operations == 20 and report.tp == 12 and report.tn == 8
    assert report.success_rate == 1.0 and report.miou == 1.0
    assert report.instances == {"box_girder": [1, 1], "pier": [2, 2]}
    assert "mIoU" in format_report(report)


def test_a_searched_class_the_scan_hardly_holds_and_the_labels_leave_out_has_no_iou(rng):
    """An approach slab buried under the road: its template is searched, one truth point
    of it lies in the cloud, and no point is labeled so; that is right, and no IoU of 0."""
    section, true, instance = planted(rng)
    true[0] = 3  # one point of the buried slab
    truth_classes = {**TRUTH_CLASSES, 3: "approach_slab"}
    searched = ["box_girder", "pier", "approach_slab"]
    report = evaluate_segmentation(section, to_pred(true), PRED_CLASSES, instance, true, truth_classes, instance, searched)
    assert "approach_slab" not in report.iou and report.miou == 1.0
    true[:40] = 3  # seen: 40 points of it, none labeled
    report = evaluate_segmentation(section, to_pred(true), PRED_CLASSES, instance, true, truth_classes, instance, searched)
    assert report.iou["approach_slab"] == 0.0 and report.miou < 0.7


def test_a_missed_pier_is_a_false_negative_and_ground_called_pier_a_false_positive(rng):
    section, true, instance = planted(rng)
    pred = to_pred(true)
    pred[(section == 3) & (true == 2)] = 0  # pier missed in section 3
    pred[(section == 7) & (true == 9)] = 5  # ground labeled pier in section 7
    report = evaluate_segmentation(
        section, pred, PRED_CLASSES, instance, true, TRUTH_CLASSES, instance, ["box_girder", "pier"]
    )
    assert (report.fn, report.fp) == (1, 1)
    assert report.success_rate == pytest.approx(18 / 20)
    assert report.iou["pier"] == pytest.approx(50 / (100 + 40))
    assert report.per_class["pier"] == {"tp": 1, "tn": 7, "fp": 1, "fn": 1}


def test_a_finding_with_mostly_wrong_points_counts_as_a_false_positive(rng):
    section, true, instance = planted(rng)
    pred = to_pred(true)
    pred[(section == 4) & (true == 9)] = 5  # 40 ground + 50 pier points called pier: still right
    pred[(section == 3) & (true == 1)] = 5  # 60 girder + 50 pier called pier: wrong majority
    report = evaluate_segmentation(
        section, pred, PRED_CLASSES, None, true, TRUTH_CLASSES, None, ["box_girder", "pier"],
        SegmentationEvalConfig(min_points=20, min_precision=0.5),
    )
    assert report.per_class["pier"]["fp"] == 1 and report.per_class["pier"]["tp"] == 1
    assert report.per_class["box_girder"]["fn"] == 1


def test_clouds_of_different_sizes_are_refused(rng):
    section, true, instance = planted(rng)
    with pytest.raises(ParameterError, match="truth points"):
        evaluate_segmentation(section, true[:-1], TRUTH_CLASSES, None, true, TRUTH_CLASSES, None, ["pier"])
