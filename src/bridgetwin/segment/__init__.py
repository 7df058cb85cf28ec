"""segment stage: sections along the axis, rasterization, template matching, review
queue, point labels and instances.

Front door: :func:`segment_cloud` (objects in, :class:`SegmentationResult` out) with its
options in :class:`SegmentConfig`; :func:`bridgetwin.segment.workflow.segment_files` runs
it from files to an output folder, whose layout :class:`SegmentOutput` owns.
"""

from bridgetwin.segment.config import SegmentConfig
from bridgetwin.segment.folder import SegmentOutput
from bridgetwin.segment.objects import SegmentationResult, segment_cloud

__all__ = ["SegmentConfig", "SegmentOutput", "SegmentationResult", "segment_cloud"]
