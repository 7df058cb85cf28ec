"""Defects as BCF topics (BCF 2.1 or 3.0, with bcf-client), so that planners open them in
the BIM tools they use. One topic per defect:

- Guid = the defect's GUID (an import finds the defect again), Title = type and element,
  Description = the notes, TopicType = the catalogue key, TopicStatus = the status,
  Priority = the severity, Labels = ``grade:N`` and ``radius:R`` (metres);
- one viewpoint selecting the element, its camera on the defect's normal looking at the
  defect. Camera coordinates are the model's local (IFC) coordinates.

An import updates the status, severity and notes of known defects and adds topics it does
not know as new defects: the element is the selected component, the position the first
hit of the camera's view ray on that element.
"""

from __future__ import annotations

import datetime as dt
import uuid
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bridgetwin.core.errors import DefectError, InputFileError

VERSIONS = ("2.1", "3.0")
#: Distance of a viewpoint's camera from its defect, metres.
CAMERA_DISTANCE = 4.0
#: Radius of a defect imported from a topic without a ``radius:`` label, metres.
DEFAULT_RADIUS = 0.25


@dataclass(frozen=True)
class TopicDefect:
    """A topic read from a BCF file. position/normal: project CRS, or None when the topic
    has no viewpoint (then it can only update a known defect)."""

    guid: str
    element: str | None
    type: str
    status: str | None
    severity: str | None
    grade: int | None
    radius: float | None
    notes: str
    camera: tuple[np.ndarray, np.ndarray] | None  # (origin, direction), project CRS


def _modules(version: str):
    if version == "2.1":
        import bcf.v2.bcfxml as bcfxml
        import bcf.v2.model as mdl
        import bcf.v2.topic as topic
        import bcf.v2.visinfo as visinfo
    elif version == "3.0":
        import bcf.v3.bcfxml as bcfxml
        import bcf.v3.model as mdl
        import bcf.v3.topic as topic
        import bcf.v3.visinfo as visinfo
    else:
        raise DefectError(f"--version: BCF {version!r} is not one of {', '.join(VERSIONS)}")
    return bcfxml, mdl, visinfo, topic


def camera_vectors(target: np.ndarray, normal: np.ndarray) -> tuple[list, list, list]:
    """Camera (position, direction, up) on ``normal`` looking at ``target``."""
    normal = np.asarray(normal, dtype=np.float64) / np.linalg.norm(normal)
    position = np.asarray(target, dtype=np.float64) + CAMERA_DISTANCE * normal
    direction = -normal
    up = np.array([0.0, 0.0, 1.0]) if abs(direction[2]) < 0.99 else np.array([0.0, 1.0, 0.0])
    up = up - direction * np.dot(up, direction)
    return position.tolist(), direction.tolist(), (up / np.linalg.norm(up)).tolist()


def export_topics(defects: list[dict], path: Path, version: str, project_name: str, to_local: np.ndarray,
                  author: str, element_names: dict[str, str]) -> int:
    """Write ``defects`` (``store.defect_dict``) as topics to the BCF file ``path``;
    ``to_local`` (4, 4) maps project CRS to the model's local coordinates."""
    from bridgetwin.io.atomic import atomic_path

    from xsdata.models.datatype import XmlDateTime

    bcfxml, mdl, visinfo, topic_module = _modules(version)
    bcf = bcfxml.BcfXml.create_new(project_name)
    for defect in defects:
        element = element_names.get(defect["element"], defect["element"])
        # The topic is the defect: its GUID and creation come from the database.
        topic = mdl.Topic(
            guid=defect["guid"], title=f"{defect['type']} on {element}", description=defect["notes"] or "",
            creation_author=defect["created_by"] or author, topic_type=defect["type"], topic_status=defect["status"],
            creation_date=XmlDateTime.from_datetime(dt.datetime.fromisoformat(defect["created"]).replace(tzinfo=dt.UTC)),
        )
        handler = topic_module.TopicHandler(topic_dir=Path(defect["guid"]))
        handler.markup = mdl.Markup(topic=topic)
        bcf.topics[defect["guid"]] = handler
        handler.topic.priority = defect["severity"]
        labels = [f"grade:{defect['grade']}", f"radius:{defect['radius']}"]
        if version == "3.0":
            handler.topic.labels = mdl.TopicLabels(label=labels)
        else:
            handler.topic.labels = labels
        target = (to_local @ np.append(defect["position"], 1.0))[:3]
        normal = to_local[:3, :3] @ np.asarray(defect["normal"])
        info = mdl.VisualizationInfo(
            guid=str(uuid.uuid4()), components=visinfo.build_components(defect["element"]),
            perspective_camera=visinfo.build_camera_from_vectors(*camera_vectors(target, normal)),
        )
        handler.add_visinfo_handler(visinfo.VisualizationInfoHandler(visualization_info=info))
    path = Path(path)
    if path.suffix.lower() not in (".bcf", ".bcfzip"):
        raise DefectError(f"{path}: a BCF file ends in .bcf or .bcfzip")
    with atomic_path(path) as tmp:
        bcf.save(tmp)
    return len(defects)


def read_topics(path: Path, to_project: np.ndarray) -> list[TopicDefect]:
    """Topics of the BCF file ``path`` (2.1 or 3.0); ``to_project`` (4, 4) maps the
    model's local coordinates to the project CRS."""
    import bcf.bcfxml

    path = Path(path)
    if not path.is_file():
        raise InputFileError(f"{path}: BCF file not found")
    try:
        bcf_file = bcf.bcfxml.load(path)
    except Exception as error:  # bcf-client raises plain errors for broken archives
        raise InputFileError(f"{path}: not a readable BCF 2.1/3.0 file ({error})") from error
    if bcf_file is None:
        raise InputFileError(f"{path}: not a readable BCF 2.1/3.0 file")
    topics = []
    for guid, handler in bcf_file.topics.items():
        topic = handler.topic
        raw = topic.labels
        labels = list(raw.label if hasattr(raw, "label") else raw or [])
        values = dict(label.split(":", 1) for label in labels if ":" in label)
        element, camera = None, None
        for viewpoint in handler.viewpoints.values():
            selected = viewpoint.get_selected_guids() or []
            element = element or (selected[0] if selected else None)
            cam = viewpoint.visualization_info.perspective_camera or viewpoint.visualization_info.orthogonal_camera
            if cam is not None and camera is None:
                origin = np.array([cam.camera_view_point.x, cam.camera_view_point.y, cam.camera_view_point.z])
                direction = np.array([cam.camera_direction.x, cam.camera_direction.y, cam.camera_direction.z])
                camera = ((to_project @ np.append(origin, 1.0))[:3], to_project[:3, :3] @ direction)
        try:
            grade = int(values["grade"]) if "grade" in values else None
            radius = float(values["radius"]) if "radius" in values else None
        except ValueError:
            raise DefectError(f"{path}: topic {guid}: labels {labels} hold no number") from None
        topics.append(TopicDefect(
            guid=topic.guid, element=element, type=(topic.topic_type or "").strip().lower().replace(" ", "_"),
            status=(topic.topic_status or "").strip().lower() or None,
            severity=(topic.priority or "").strip().lower() or None, grade=grade, radius=radius,
            notes=topic.description or "", camera=camera,
        ))
    return topics
