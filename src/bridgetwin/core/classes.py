"""The default table of element classes: id (stored in LAS classification) -> name.

Names are keys of the ontology (``model``). Id 0 means "not labeled". A cloud carries its
own table in :attr:`PointCloud.classes`, so a template may declare a class not listed here;
:func:`class_id` then gives it the next free id.
"""

UNLABELED = 0

DEFAULT_CLASSES: dict[int, str] = {
    0: "unlabeled",
    1: "box_girder",
    2: "pier",
    3: "bearing",
    4: "abutment",
    5: "guardrail",
    6: "road_divider",
    7: "pavement",
    8: "drain_pipe",
    9: "ground",
    10: "vegetation",
}


def class_id(classes: dict[int, str], name: str) -> tuple[int, dict[int, str]]:
    """Id of class ``name`` in ``classes``; adds it with the next free id if absent.

    Returns the id and the (possibly extended) table; ``classes`` itself is not modified.
    """
    for key, value in classes.items():
        if value == name:
            return key, classes
    new_id = max(classes, default=0) + 1
    if new_id > 255:
        from bridgetwin.core.errors import ParameterError

        raise ParameterError(f"class table: more than 255 classes, cannot add '{name}'")
    return new_id, {**classes, new_id: name}


def class_name(classes: dict[int, str], key: int) -> str:
    """Name of class id ``key``; ``"class_<id>"`` when the table does not know it."""
    return classes.get(int(key), f"class_{int(key)}")
