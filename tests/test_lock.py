"""requirements.lock pins every dependency that pyproject.toml declares (rerun scripts/lock
after changing them)."""

import tomllib
from pathlib import Path

from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parents[1]


def declared() -> list[Requirement]:
    """The requirements of the package, of every extra and of its build backend."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    texts = list(project["project"]["dependencies"]) + list(project["build-system"]["requires"])
    for extra in project["project"]["optional-dependencies"].values():
        texts += extra
    requirements = [Requirement(t) for t in texts]
    return [r for r in requirements if canonicalize_name(r.name) != "bridgetwin"]


def pinned() -> dict[str, str]:
    pins = {}
    for line in (ROOT / "requirements.lock").read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            name, version = line.split("==")
            pins[canonicalize_name(name)] = version.strip()
    return pins


def test_the_lock_pins_every_declared_dependency_within_its_range():
    pins = pinned()
    missing = [str(r) for r in declared() if canonicalize_name(r.name) not in pins]
    assert not missing, f"not in requirements.lock, rerun scripts/lock: {missing}"
    outside = [
        f"{r} (locked {pins[canonicalize_name(r.name)]})"
        for r in declared()
        if not r.specifier.contains(pins[canonicalize_name(r.name)], prereleases=True)
    ]
    assert not outside, f"requirements.lock is older than pyproject.toml, rerun scripts/lock: {outside}"
    assert len(pins) > len(declared())  # transitive dependencies are pinned too


def test_every_pin_names_one_exact_version():
    for name, version in pinned().items():
        assert version and not any(c in version for c in "<>=~!*, "), (name, version)
