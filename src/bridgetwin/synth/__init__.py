"""synth stage: parametric bridges with ground truth, design templates and (in
:mod:`bridgetwin.synth.scan`) simulated laser scans of them: the paper's box girder
(:mod:`bridgetwin.synth.params`) and a family of bridge types
(:mod:`bridgetwin.synth.family`) with a seeded random draw from it."""

from bridgetwin.synth.bridge import SynthBridge, build_bridge
from bridgetwin.synth.family import FAMILY_PRESETS, FamilyParams, random_params
from bridgetwin.synth.output import SynthWritten, read_truth, truth_record, write_synth
from bridgetwin.synth.params import PRESETS, BridgeParams, apply_overrides, preset
from bridgetwin.synth.templates import TemplateConfig, design_templates

__all__ = [
    "FAMILY_PRESETS",
    "PRESETS",
    "FamilyParams",
    "BridgeParams",
    "SynthBridge",
    "SynthWritten",
    "TemplateConfig",
    "apply_overrides",
    "build_bridge",
    "design_templates",
    "preset",
    "random_params",
    "read_truth",
    "truth_record",
    "write_synth",
]
