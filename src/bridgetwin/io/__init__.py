"""Point cloud, mesh, axis and template files.

The front door for point clouds is :func:`read_cloud` / :func:`write_cloud`, which pick
the format from the extension (.las .laz .e57 .ply .xyz .pts .txt). LAS/LAZ files can also
be streamed with :func:`iter_las_chunks` and :class:`LasChunkWriter`. The JSON metadata that
files carry (class tables, origin, CRS, template sidecars) is checked in one place,
:mod:`bridgetwin.io.schema`, by every reader.
"""

from bridgetwin.io.config import DEFAULT_IO, CloudIOConfig
from bridgetwin.io.e57 import E57Scan, read_e57, write_e57, write_e57_scans
from bridgetwin.io.info import CloudInfo, cloud_info, cloud_spacing
from bridgetwin.io.las import LasChunkWriter, LasInfo, iter_las_chunks, las_info, read_las, write_las
from bridgetwin.io.registry import (
    CloudFormat,
    read_cloud,
    register_format,
    supported_extensions,
    write_cloud,
)
from bridgetwin.io.ply import read_ply, write_ply
from bridgetwin.io.text import read_text, write_text

__all__ = [
    "DEFAULT_IO",
    "CloudFormat",
    "CloudIOConfig",
    "CloudInfo",
    "E57Scan",
    "LasChunkWriter",
    "LasInfo",
    "cloud_info",
    "cloud_spacing",
    "iter_las_chunks",
    "las_info",
    "read_cloud",
    "read_e57",
    "read_las",
    "read_ply",
    "read_text",
    "register_format",
    "supported_extensions",
    "write_cloud",
    "write_e57",
    "write_e57_scans",
    "write_las",
    "write_ply",
    "write_text",
]
