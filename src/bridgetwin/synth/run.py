"""Make a synthetic data set in one call: bridge, simulated scan, templates."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bridgetwin.core.classes import DEFAULT_CLASSES
from bridgetwin.core.config import override_config
from bridgetwin.core.errors import EmptyCloudError, ParameterError
from bridgetwin.core.types import PointCloud, Template
from bridgetwin.synth.bridge import SynthBridge, build_bridge
from bridgetwin.synth.params import apply_overrides, preset
from bridgetwin.synth.scan import ScanConfig, simulate_scan
from bridgetwin.synth.templates import design_templates

#: Scan options that differ from :class:`ScanConfig`'s defaults per preset. The demo keeps
#: a narrow ground band so its scan stays near 3 M points: at 5 cm the surfaces of a
#: 120 m deck alone hold about 1.9 M points.
PRESET_SCAN: dict[str, dict[str, object]] = {
    "demo": {"ground_margin": 5.0},
    "skewed": {"ground_margin": 5.0},
    # like the third-party check's scans: 6-8 stations, none under the deck
    "beam-slab-check": {"ground_station_spacing": 60.0, "under_station_spacing": 0.0, "deck_station_spacing": 60.0},
    "box-2cell-check": {"ground_station_spacing": 60.0, "under_station_spacing": 0.0, "deck_station_spacing": 60.0},
}


@dataclass(frozen=True, eq=False)
class Synthetic:
    """A synthetic bridge with its scan (None when not scanned) and design templates."""

    bridge: SynthBridge
    cloud: PointCloud | None
    templates: list[Template]
    scan_config: ScanConfig


def scan_config_for(preset_name: str, options: dict[str, object], seed: int) -> ScanConfig:
    """The preset's scan options with ``options`` (ScanConfig field -> value) on top."""
    from bridgetwin.synth.family import ontology_keys

    known = set(DEFAULT_CLASSES.values()) | ontology_keys()
    chosen = options.get("incomplete_classes")
    if isinstance(chosen, str):
        chosen = tuple(c.strip() for c in chosen.split(",") if c.strip())
        options = {**options, "incomplete_classes": chosen}
    if chosen is not None:
        unknown = [c for c in chosen if c not in known]
        if unknown or not chosen:
            raise ParameterError(
                f"incomplete_classes: unknown class {', '.join(unknown) or '(none given)'}; "
                f"use names such as {', '.join(list(DEFAULT_CLASSES.values())[1:9])}"
            )
    table = {**PRESET_SCAN.get(preset_name, {}), **options, "seed": seed}
    return override_config(ScanConfig(), table, "scan")


#: metres; a template pixel finer than this rasterises the bridge into terabytes
MIN_PIXEL_SIZE, MAX_PIXEL_SIZE = 0.01, 1.0


def synthesize(
    preset_name: str,
    overrides: list[str] | dict[str, str] = (),
    scan_options: dict[str, object] | None = None,
    seed: int = 0,
    pixel_size: float = 0.10,
    scan: bool = True,
) -> Synthetic:
    """Build preset ``preset_name`` with bridge ``overrides``, scan it, make templates.

    ``random`` draws the bridge from the whole family with ``seed`` (which also seeds the
    terrain and the scan). All options are checked before anything is built.
    """
    if seed < 0:
        raise ParameterError(f"seed: must be a whole number >= 0, got {seed}")
    params = apply_overrides(preset(preset_name, seed), overrides)
    scan_config = scan_config_for(preset_name, dict(scan_options or {}), seed)
    if not MIN_PIXEL_SIZE <= pixel_size <= MAX_PIXEL_SIZE:
        raise ParameterError(
            f"pixel_size: must be from {MIN_PIXEL_SIZE:g} to {MAX_PIXEL_SIZE:g} metres, got {pixel_size}"
        )
    bridge = build_bridge(params, np.random.default_rng(seed))
    templates = design_templates(bridge, pixel_size, survey=scan_config)
    cloud = simulate_scan(bridge, scan_config) if scan else None
    if cloud is not None and len(cloud) == 0:
        raise EmptyCloudError(
            f"synth: the scan of {preset_name} holds no point (spacing {scan_config.spacing:g} m); "
            "give a finer --spacing"
        )
    return Synthetic(bridge, cloud, templates, scan_config)
