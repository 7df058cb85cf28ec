"""Tolerances and defaults of point cloud file I/O, kept in one documented place."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class CloudIOConfig:
    """Defaults of the point cloud readers and writers.

    las_scale : LAS/LAZ coordinate resolution, metres (0.001 = 1 mm)
    las_version : LAS version written by default, "1.4" (point format 6/7) or "1.2" (1/3)
    chunk_size : points per chunk when streaming LAS/LAZ files
    text_block_bytes : bytes parsed at a time when reading XYZ/PTS/TXT files
    text_precision : decimals written for coordinates in XYZ/PTS/TXT files (metres)
    header_probe_bytes : bytes of a text or PLY file inspected to find its header
    spacing_sample : points sampled to estimate the point spacing (``info``): the median
        distance from each to its nearest other point of the whole cloud (exact for the
        sample, seeded)
    info_memory_points : LAS/LAZ files up to this many points keep their coordinates in
        memory while ``info`` streams them (24 bytes a point, 0.5 GB at the limit, and
        about as much for the KD-tree of them, faster than a second pass); larger files
        are decompressed a second time and searched block by block
    seed : random seed of every sample drawn by I/O, so ``info`` is reproducible
    """

    las_scale: float = 0.001
    las_version: str = "1.4"
    chunk_size: int = 1_000_000
    text_block_bytes: int = 64 * 1024 * 1024
    text_precision: int = 4
    header_probe_bytes: int = 65536
    spacing_sample: int = 100_000
    info_memory_points: int = 20_000_000
    seed: int = 0


DEFAULT_IO = CloudIOConfig()
