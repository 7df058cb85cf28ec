"""synth stage: parametric box-girder bridges with ground truth, design templates and
(in :mod:`bridgetwin.synth.scan`) simulated laser scans of them."""

from bridgetwin.synth.bridge import SynthBridge, build_bridge
from bridgetwin.synth.output import SynthWritten, read_truth, truth_record, write_synth
from bridgetwin.synth.params import PRESETS, BridgeParams, apply_overrides, preset
from bridgetwin.synth.templates import TemplateConfig, design_templates

__all__ = [
    "PRESETS",
    "BridgeParams",
    "SynthBridge",
    "SynthWritten",
    "TemplateConfig",
    "apply_overrides",
    "build_bridge",
    "design_templates",
    "preset",
    "read_truth",
    "truth_record",
    "write_synth",
]
