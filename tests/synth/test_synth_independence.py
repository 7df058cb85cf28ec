"""The synthetic truth is built without the stages it is used to measure.

A bug in ``bridgetwin.mesh`` (sweeps) or ``bridgetwin.segment`` (section rasters) must not
appear in the truth meshes or templates as well as in the result, where a comparison would
hide it. So synth names only the foundation packages (core types, config and errors; io
writers; the axis frame) and the ontology reader, and none of the modules it names reaches
a stage through its own imports. Checked on the source with ``ast``, function-level
(lazy) imports included.

One edge is allowed, and only from ``synth.templates``: a family bridge's design templates
are cut from a labeled cloud of its design with ``template derive``, as a user cuts them
from a labeled design model. They are segment's input, not truth: the truth meshes and
labels do not pass through it, and every measure compares against those.
"""

from __future__ import annotations

import ast
from pathlib import Path

import bridgetwin

SRC = Path(bridgetwin.__file__).resolve().parent

#: what synth may import by name, with the reason
ALLOWED = {
    "bridgetwin.synth": "itself",
    "bridgetwin.core": "types, config checking and errors every stage shares",
    "bridgetwin.io": "writing the data set",
    "bridgetwin.axis.frame": "the station / offset / height frame of the design axis",
    "bridgetwin.model.ontology": "the ontology's class keys, to check class names in parameters",
}
#: the one import of a stage synth may make, by the module that makes it
DESIGN_CUT = {"bridgetwin.synth.templates": "bridgetwin.segment.templates"}
#: stages under test; nothing synth imports may reach them
STAGES = ("bridgetwin.mesh", "bridgetwin.segment", "bridgetwin.prepare", "bridgetwin.evaluate",
          "bridgetwin.defects", "bridgetwin.structural", "bridgetwin.report", "bridgetwin.pipeline")


def _under(name: str, prefix: str) -> bool:
    return name == prefix or name.startswith(prefix + ".")


def _file(module: str) -> Path | None:
    parts = module.split(".")[1:]
    for path in (SRC.joinpath(*parts).with_suffix(".py"), SRC.joinpath(*parts, "__init__.py")):
        if path.is_file():
            return path
    return None


def _module_of(path: Path) -> str:
    parts = path.relative_to(SRC).with_suffix("").parts
    return ".".join(["bridgetwin", *(parts[:-1] if parts[-1] == "__init__" else parts)])


def imports_of(path: Path) -> set[str]:
    """The bridgetwin modules a source file imports anywhere in it (relative ones resolved;
    ``from package import name`` also counts ``package.name`` when that is a module)."""
    module = _module_of(path)
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")
                anchor = anchor[: len(anchor) - node.level + 1]
                base = ".".join([*anchor, base]) if base else ".".join(anchor)
            names = [base] + [f"{base}.{alias.name}" for alias in node.names if _file(f"{base}.{alias.name}")]
        else:
            continue
        found |= {n for n in names if _under(n, "bridgetwin") and n != "bridgetwin"}
    return found


def test_synth_imports_only_the_foundation_and_itself():
    offending = {
        f"{path.relative_to(SRC)}: {name}"
        for path in sorted((SRC / "synth").glob("*.py"))
        for name in imports_of(path)
        if not any(_under(name, allowed) for allowed in ALLOWED) and DESIGN_CUT.get(_module_of(path)) != name
    }
    assert not offending, f"synth imports code it should not depend on: {sorted(offending)}"


def test_nothing_synth_imports_reaches_a_stage_under_test():
    chains: dict[str, str] = {}
    todo = [_module_of(path) for path in sorted((SRC / "synth").glob("*.py"))]
    for name in todo:
        chains.setdefault(name, name)
    reached = []
    while todo:
        name = todo.pop()
        path = _file(name)
        if path is None:
            continue
        for imported in imports_of(path):
            if imported in chains or DESIGN_CUT.get(name) == imported:
                continue
            chains[imported] = f"{chains[name]} -> {imported}"
            if any(_under(imported, stage) for stage in STAGES):
                reached.append(chains[imported])
            else:
                todo.append(imported)
    assert not reached, f"synth reaches a stage under test: {reached}"


def test_the_truth_is_built_without_the_design_cut():
    # the builders of truth meshes and scans never import the module that cuts templates
    for builder in ("bridge", "family_bridge", "scan", "solids", "family"):
        assert "bridgetwin.synth.templates" not in imports_of(SRC / "synth" / f"{builder}.py")


def test_the_import_scan_sees_imports_inside_functions():
    # the checker itself: an import inside a function is found
    path = SRC / "synth" / "bridge.py"
    assert "bridgetwin.synth.family_bridge" in imports_of(path)
    assert "bridgetwin.synth.solids" in imports_of(path)
