import numpy as np
import pytest

from bridgetwin.core.errors import EmptyCloudError, ParameterError
from bridgetwin.prepare import PrepareConfig, prepare_cloud


@pytest.mark.parametrize(
    "options, name",
    [
        ({"spacing": 0.0}, "spacing"),
        ({"spacing": -1.0}, "spacing"),
        ({"crop_box": (0, 0, 0, 1, 1)}, "crop_box"),
        ({"crop_box": (2, 0, 0, 1, 1, 1)}, "crop_box"),
        ({"crop_polygon": ((0, 0), (1, 1))}, "crop_polygon"),
        ({"sor_k": -1}, "sor_k"),
        ({"sor_std_ratio": 0}, "sor_std_ratio"),
        ({"ror_radius": -0.1}, "ror_radius"),
        ({"ror_min_neighbours": 1.5}, "ror_min_neighbours"),
    ],
)
def test_impossible_options_are_parameter_errors_naming_the_option(options, name):
    with pytest.raises(ParameterError, match=name):
        PrepareConfig(**options)


def test_a_crop_that_removes_every_point_is_an_empty_cloud_error_naming_the_crop(bridge_cloud):
    config = PrepareConfig(crop_box=(100, 100, 0, 101, 101, 1))
    with pytest.raises(EmptyCloudError, match="crop box 100,100,0,101,101,1"):
        prepare_cloud(bridge_cloud, config)


def test_the_radius_defaults_to_four_voxels_and_bounds_the_tile_halo():
    config = PrepareConfig(spacing=0.1)
    assert config.radius == pytest.approx(0.4)
    assert config.neighbourhood == pytest.approx(max(0.4, config.sor_max_distance))
    off = PrepareConfig(sor_k=0, ror_min_neighbours=0)
    assert off.neighbourhood == 0


def test_prepare_with_both_tests_off_is_pure_subsampling(bridge_cloud):
    from bridgetwin.prepare import voxel_subsample

    out, report = prepare_cloud(bridge_cloud, PrepareConfig(sor_k=0, ror_min_neighbours=0))
    assert np.array_equal(out.xyz, voxel_subsample(bridge_cloud, 0.05).xyz)
    assert report.statistical_outliers == report.radius_outliers == 0


def test_options_from_a_project_table_are_checked_and_converted():
    from bridgetwin.core.config import config_from_table

    config = config_from_table(
        PrepareConfig, {"spacing": "0.1", "crop_box": "0,0,0,10,10,5", "sor_k": "6"}, "prepare"
    )
    assert config.spacing == 0.1 and config.sor_k == 6
    assert config.crop_box == (0.0, 0.0, 0.0, 10.0, 10.0, 5.0)
    with pytest.raises(ParameterError, match="unknown option 'spacing_m'"):
        config_from_table(PrepareConfig, {"spacing_m": 0.1}, "prepare")
