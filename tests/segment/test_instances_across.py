"""Element instances from fragments: an abutment across the bridge with its middle hidden
is one abutment, while elements side by side or in a row stay apart."""

import numpy as np
import pytest

from bridgetwin.segment.config import InstanceConfig, SegmentConfig
from bridgetwin.segment.instances import number_instances

CLASSES = {
    1: "box_girder", 2: "pier", 3: "bearing", 4: "abutment", 5: "guardrail", 6: "road_divider", 8: "drain_pipe",
}


def _box(rng, low, high, n):
    """(n, 3) points uniform in the box ``low``..``high`` (station, offset, height), metres."""
    return rng.uniform(low, high, (n, 3))


def _bridge(hidden: list[tuple[float, float]], seed: int = 0):
    """A 200 m bridge in the axis frame: (N, 3) sth, (N,) class ids, (N,) true element ids.

    An abutment at each end, 15 m across, 6 m tall and 3 m deep, with the offset ranges
    ``hidden`` removed (an occluded middle); piers 50 m apart, two bearings on each pier
    6 m apart across, two guardrails and two drain pipes along the whole bridge.
    """
    rng = np.random.default_rng(seed)
    parts, label, element = [], [], []

    def add(points, class_id):
        parts.append(points)
        label.append(np.full(len(points), class_id, np.uint8))
        element.append(np.full(len(points), len(parts), np.int32))

    for s0 in (-3.0, 200.0):
        wall = _box(rng, (s0, -7.5, -6.0), (s0 + 3.0, 7.5, 0.0), 6000)
        for lo, hi in hidden:
            wall = wall[(wall[:, 1] < lo) | (wall[:, 1] > hi)]
        add(wall, 4)
    for s in (50.0, 100.0, 150.0):
        add(_box(rng, (s - 1.0, -1.5, -20.0), (s + 1.0, 1.5, -3.6), 3000), 2)
        for t in (-3.0, 3.0):
            add(_box(rng, (s - 0.3, t - 0.3, -3.5), (s + 0.3, t + 0.3, -3.1), 200), 3)
    for t in (-7.0, 7.0):
        add(_box(rng, (0.0, t - 0.1, 0.2), (200.0, t + 0.1, 1.2), 8000), 5)
    for t in (-5.5, 5.5):
        add(_box(rng, (0.0, t - 0.15, -0.8), (200.0, t + 0.15, -0.5), 6000), 8)
    return np.concatenate(parts), np.concatenate(label), np.concatenate(element)


def _one_to_one(instance: np.ndarray, label: np.ndarray, element: np.ndarray) -> bool:
    """True when every true element is exactly one instance and every instance one element."""
    pairs = {(int(c), int(e), int(i)) for c, e, i in zip(label, element, instance)}
    if any(i == 0 for _, _, i in pairs):
        return False
    by_element = {}
    by_instance = {}
    for c, e, i in pairs:
        by_element.setdefault(e, set()).add(i)
        by_instance.setdefault((c, i), set()).add(e)
    return all(len(v) == 1 for v in by_element.values()) and all(len(v) == 1 for v in by_instance.values())


@pytest.mark.parametrize(
    "hidden",
    [
        [(-4.0, -1.0), (2.0, 4.5)],  # three fragments across the bridge
        [(-4.5, 4.5)],  # 60 % of the width hidden: the gap is wider than each part
    ],
)
def test_an_abutment_with_hidden_parts_across_the_bridge_is_one_instance_and_the_rest_stay_apart(hidden):
    sth, label, element = _bridge(hidden)
    instance, infos = number_instances(sth, label, CLASSES, SegmentConfig())
    count = {name: sum(i.class_name == name for i in infos) for name in CLASSES.values()}
    assert count == {
        "box_girder": 0, "pier": 3, "bearing": 6, "abutment": 2, "guardrail": 2, "road_divider": 0, "drain_pipe": 2,
    }
    assert _one_to_one(instance, label, element)
    # without the rule across the bridge, the abutments fall apart into their visible parts
    apart = number_instances(sth, label, CLASSES, SegmentConfig(instance=InstanceConfig(instance_across_ratio=0.0)))[1]
    assert sum(i.class_name == "abutment" for i in apart) == 2 * (len(hidden) + 1)


def test_a_girder_with_a_hole_longer_than_the_merge_gap_is_one_instance_but_piers_in_a_row_are_not():
    rng = np.random.default_rng(3)
    # 12 m of girder missed by the matches; each piece runs along less than half the bridge
    girder = np.concatenate([_box(rng, (0, -3.0, -0.4), (88, 3.0, 0.0), 8000),
                             _box(rng, (100, -3.0, -0.4), (199, 3.0, 0.0), 9000)])
    piers = np.concatenate([_box(rng, (s - 1.0, -1.5, -20.0), (s + 1.0, 1.5, -3.6), 2000) for s in (50, 100)])
    sth = np.concatenate([girder, piers])
    label = np.repeat(np.array([1, 2], np.uint8), [len(girder), len(piers)])
    instance, infos = number_instances(sth, label, CLASSES, SegmentConfig())
    assert sorted(i.class_name for i in infos) == ["box_girder", "pier", "pier"]
    assert set(instance[: len(girder)]) == {1}
    assert set(instance[len(girder):len(girder) + 2000]) == {1} and set(instance[-2000:]) == {2}
    apart = InstanceConfig(instance_hole_ratio=0.1, instance_continuous=False)
    split = number_instances(sth, label, CLASSES, SegmentConfig(instance=apart))[1]
    assert sum(i.class_name == "box_girder" for i in split) == 2


def test_a_short_piece_of_a_guardrail_or_divider_far_from_the_rest_joins_it_but_not_the_other_guardrail():
    rng = np.random.default_rng(4)
    left = _box(rng, (0, -7.1, 0.2), (150, -6.9, 1.2), 6000)
    piece = _box(rng, (190, -7.1, 0.2), (195, -6.9, 1.2), 300)  # 40 m of it hidden
    right = _box(rng, (0, 6.9, 0.2), (195, 7.1, 1.2), 8000)
    divider = _box(rng, (0, -0.2, 0.0), (60, 0.2, 0.8), 3000)  # under a third of the bridge
    end = _box(rng, (188, -0.2, 0.0), (195, 0.2, 0.8), 400)  # the rest missed
    sth = np.concatenate([left, piece, right, divider, end])
    sizes = [len(left), len(piece), len(right), len(divider), len(end)]
    label = np.repeat(np.array([5, 5, 5, 6, 6], np.uint8), sizes)
    instance, infos = number_instances(sth, label, CLASSES, SegmentConfig())
    rails = [(i.number, i.side) for i in infos if i.class_name == "guardrail"]
    assert rails == [(1, "left"), (2, "right")]
    rail = instance[label == 5]
    assert set(rail[: len(left) + len(piece)]) == {1} and set(rail[len(left) + len(piece):]) == {2}
    assert set(instance[label == 6]) == {1}
    # a divider piece is no longer than its section many times over: it stays apart
    apart = InstanceConfig(instance_along_ratio=1e3, instance_continuous=False)
    short = number_instances(sth, label, CLASSES, SegmentConfig(instance=apart))[1]
    assert sum(i.class_name == "road_divider" for i in short) == 2


def test_a_pavement_hidden_over_half_the_bridge_is_one_element_but_the_approach_slabs_are_two():
    rng = np.random.default_rng(6)
    classes = {1: "pavement", 2: "approach_slab"}
    # a 12 m wide pavement seen over 0-50 m and 150-200 m (a lorry, or the matching, hid
    # the middle), the approach slabs before and after the bridge on its line
    pavement = np.concatenate([_box(rng, (0, -6.0, -0.1), (50, 6.0, 0.0), 6000),
                               _box(rng, (150, -6.0, -0.1), (200, 6.0, 0.0), 6000)])
    slabs = np.concatenate([_box(rng, (-8, -6.0, -0.4), (-1, 6.0, -0.1), 2000),
                            _box(rng, (201, -6.0, -0.4), (208, 6.0, -0.1), 2000)])
    sth = np.concatenate([pavement, slabs])
    label = np.repeat(np.array([1, 2], np.uint8), [len(pavement), len(slabs)])
    instance, infos = number_instances(sth, label, classes, SegmentConfig())
    assert sorted(i.class_name for i in infos) == ["approach_slab", "approach_slab", "pavement"]
    assert set(instance[label == 1]) == {1}
    # without the rule, the 100 m hole splits the pavement
    apart = SegmentConfig(instance=InstanceConfig(instance_continuous=False))
    assert sum(i.class_name == "pavement" for i in number_instances(sth, label, classes, apart)[1]) == 2


@pytest.mark.parametrize("name", ["instance_hole_ratio", "instance_across_ratio", "instance_along_ratio"])
def test_a_negative_instance_ratio_is_refused_naming_the_option(name):
    from bridgetwin.core.errors import ParameterError

    with pytest.raises(ParameterError, match=name):
        SegmentConfig(instance=InstanceConfig(**{name: -1.0}))


def test_the_columns_of_a_bent_stay_apart_while_a_wall_split_by_a_shadow_joins():
    """Three round columns 3 m apart under one cap, each 0.8 m wide and 6 m high, are three
    instances: an upright element is joined across only within twice its width, not its
    height. The two halves of a 8 m wide wall pier with a 1 m hidden middle are one."""
    import numpy as np

    from bridgetwin.segment.config import SegmentConfig
    from bridgetwin.segment.instances import number_instances

    rng = np.random.default_rng(5)

    def block(t0, t1, h0, h1, n=3000, s=(19.6, 20.4)):
        return np.column_stack([rng.uniform(*s, n), rng.uniform(t0, t1, n), rng.uniform(h0, h1, n)])

    columns = np.vstack([block(t - 0.4, t + 0.4, -8.0, -2.0) for t in (-3.0, 0.0, 3.0)])
    wall = np.vstack([block(-4.0, -0.5, -8.0, -2.0, s=(49.0, 51.0)), block(0.5, 4.0, -8.0, -2.0, s=(49.0, 51.0))])
    sth = np.vstack([columns, wall])
    label = np.full(len(sth), 2, np.uint8)
    _, infos = number_instances(sth, label, {2: "pier"}, SegmentConfig())
    stations = sorted(round(i.s_min) for i in infos)
    assert stations == [20, 20, 20, 49], infos
