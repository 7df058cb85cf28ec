"""prepare stage: crop, outlier removal, voxel subsampling, streaming of large LAS/LAZ."""

from bridgetwin.prepare.config import PrepareConfig
from bridgetwin.prepare.crop import (
    box_mask,
    crop_box,
    crop_mask,
    crop_polygon,
    polygon_mask,
    read_polygon,
)
from bridgetwin.prepare.outliers import (
    mean_neighbour_distance,
    neighbour_distances,
    radius_outlier_mask,
    remove_radius_outliers,
    remove_statistical_outliers,
    statistical_outlier_mask,
)
from bridgetwin.prepare.folder import PrepareOutput
from bridgetwin.prepare.objects import PrepareReport, prepare_cloud
from bridgetwin.prepare.workflow import prepare_file, should_stream
from bridgetwin.prepare.subsample import voxel_subsample, voxel_subsample_index

__all__ = [
    "PrepareConfig",
    "PrepareOutput",
    "PrepareReport",
    "box_mask",
    "crop_box",
    "crop_mask",
    "crop_polygon",
    "mean_neighbour_distance",
    "neighbour_distances",
    "polygon_mask",
    "prepare_cloud",
    "prepare_file",
    "radius_outlier_mask",
    "read_polygon",
    "remove_radius_outliers",
    "remove_statistical_outliers",
    "should_stream",
    "statistical_outlier_mask",
    "voxel_subsample",
    "voxel_subsample_index",
]
