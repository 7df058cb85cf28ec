import numpy as np

from bridgetwin.prepare import PrepareConfig
from bridgetwin.prepare.workflow import TileGrid


def test_each_tile_receives_exactly_its_core_and_halo_voxels(rng):
    grid = TileGrid(spacing=0.1, voxels_per_tile=10, halo=3)
    keys = rng.integers(-40, 40, (3000, 3))
    tile, index = grid.assign(keys)
    got = {(int(a), int(b), int(i)) for (a, b), i in zip(tile, index)}
    expected = set()
    for i, (kx, ky, _) in enumerate(keys):
        for tx in range(-6, 6):
            for ty in range(-6, 6):
                if tx * 10 - 3 <= kx < tx * 10 + 13 and ty * 10 - 3 <= ky < ty * 10 + 13:
                    expected.add((tx, ty, i))
    assert got == expected
    order = np.lexsort((index, tile[:, 1], tile[:, 0]))
    assert np.array_equal(order, np.arange(len(order)))  # grouped by tile, input order kept


def test_tiles_are_sized_from_the_occupied_area_when_the_bounding_box_is_mostly_empty(rng):
    config = PrepareConfig(spacing=0.05, tile_points=10_000)
    strip = np.column_stack([rng.uniform(0, 100, 50_000), rng.uniform(0, 2, 50_000), np.zeros(50_000)])
    far = strip + (0.0, 500.0, 0.0)  # the same density, with an empty band in between
    both = np.concatenate([strip, far])
    bounds = np.array([both.min(axis=0), both.max(axis=0)])
    grid = TileGrid.for_scan(len(both), bounds, strip, config)
    edge = grid.voxels_per_tile * config.spacing
    assert 0.7 < edge / np.sqrt(10_000 / 250.0) < 1.3  # 250 points per occupied m^2
    assert grid.halo * config.spacing >= config.neighbourhood


def test_tiles_are_sized_from_the_mean_density_when_the_first_chunk_is_sparse(rng):
    config = PrepareConfig(spacing=0.05, tile_points=10_000)
    sparse = np.column_stack([rng.uniform(0, 100, 1000), rng.uniform(0, 100, 1000), np.zeros(1000)])
    bounds = np.array([[0.0, 0.0, 0.0], [100.0, 100.0, 10.0]])
    grid = TileGrid.for_scan(4_000_000, bounds, sparse, config)  # 400 points per m^2
    edge = grid.voxels_per_tile * config.spacing
    assert 0.9 < edge / np.sqrt(10_000 / 400.0) < 1.1
