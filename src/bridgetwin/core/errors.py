"""One exception hierarchy for every stage.

Every message names the file or parameter at fault and says what to do. The CLI prints
``str(error)`` on one line of stderr and exits with :attr:`BridgetwinError.exit_code` (2: the
data or a value cannot work; 3: a partial result); it never shows a traceback. Usage errors
(an unknown option or command) are the command line's own and exit with 64.
"""


class BridgetwinError(Exception):
    """Base of every error bridgetwin raises on purpose."""

    #: the CLI's exit code for this error
    exit_code = 2


class InputFileError(BridgetwinError):
    """A file is missing, unreadable, truncated, corrupt or of an unknown format."""


class ParameterError(BridgetwinError):
    """A parameter has a value that cannot work (spacing <= 0, t2 > t1, ...)."""


class EmptyCloudError(BridgetwinError):
    """A point cloud has no points, or an operation removed all of them."""


class InvalidCloudError(BridgetwinError):
    """A point cloud's arrays are inconsistent or hold NaN/inf coordinates."""


class AxisError(BridgetwinError):
    """No bridge axis can be found, or a given axis does not fit the cloud."""


class TemplateError(BridgetwinError):
    """A template or its JSON sidecar is missing, broken or cannot be matched."""


class SegmentationError(BridgetwinError):
    """Template matching cannot run on this cloud with these templates."""


class MeshError(BridgetwinError):
    """An element instance cannot be meshed (too few points, all on a plane, ...)."""


class OntologyError(BridgetwinError):
    """The ontology is not valid OWL/Turtle or describes an impossible structure."""


class ModelError(BridgetwinError):
    """The IFC model cannot be built or written."""


class ProjectError(BridgetwinError):
    """A project file has an unknown key, a wrong type or a missing input."""


class DefectError(BridgetwinError):
    """The defect database or a defect document is invalid."""


class StructuralError(BridgetwinError):
    """The analytical model cannot be derived or computed (no axis or bearings, a section
    that cannot be cut, a material without stiffness, a mechanism)."""


class StaleVersionError(DefectError):
    """A record changed since the version an edit was made on (optimistic locking)."""


class PartialResultError(BridgetwinError):
    """A stage made part of its result: what succeeded is written, the rest failed.

    The CLI exits with code 3, so scripts can tell it from a run that made nothing."""

    exit_code = 3


class OutputBusyError(BridgetwinError):
    """Another bridgetwin run is writing the same output folder or file."""


def describe_error(error: BaseException) -> str:
    """``Type: first line of the message`` of a library's exception, to quote it inside
    one-line messages (``InputFileError(f"{path}: not readable ({describe_error(e)})")``).

    >>> describe_error(ValueError("could not convert 'x'\\nmore detail"))
    "ValueError: could not convert 'x'"
    """
    lines = str(error).strip().splitlines()
    return f"{type(error).__name__}: {lines[0].strip() if lines else 'no details'}"
