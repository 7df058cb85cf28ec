"""Reader fuzzing at a larger count than the tests: every reader of point clouds, template
sidecars and IFC axes on seeded random byte flips and truncations of small valid files,
and on files whose JSON metadata has the wrong shape.

    .venv/bin/python bench/fuzz_readers.py [--cases 300] [--seed 12]

Each case ends in 'ok' (read), 'clean' (a BridgetwinError of one line naming the file),
'unclear' (a BridgetwinError that does not) or another exception (a bug). Each group of
cases runs in its own process under a memory cap, so a case that exhausts the memory or
hangs is counted ('crashed', 'hung') and ends its group only. Prints a table per reader and
writes bench/results/fuzz_readers.json.
"""

from __future__ import annotations

import argparse
import ctypes
import gc
import json
import resource
import subprocess
import sys
import tempfile
from collections import Counter
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

for folder in ("io", "axis"):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / folder))

import axis_samples  # noqa: E402
import fuzz_samples as fs  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"


KEEP: Path | None = None  # --keep: where the inputs that did not end cleanly are copied


def flips(name, sample: Path, read, cases: int, rng, work: Path) -> Counter:
    data = sample.read_bytes()
    target = work / f"fuzz{sample.suffix}"
    tally = Counter()
    for number in range(cases):
        target.write_bytes(fs.random_mutation(data, rng))
        result = fs.outcome(read, target)
        tally[result] += 1
        if result == "MemoryError":  # give the memory back before the next case
            gc.collect()
            ctypes.CDLL("libc.so.6").malloc_trim(0)
        if KEEP is not None and result not in ("ok", "clean"):
            KEEP.mkdir(parents=True, exist_ok=True)
            (KEEP / f"{name.replace(' ', '_')}-{number}-{result.replace(' ', '_')}{sample.suffix}").write_bytes(
                target.read_bytes()
            )
    return tally


def cloud_metadata(work: Path, samples: dict[str, Path]) -> dict[str, Counter]:
    """Wrong-shaped metadata in the LAS VLR, the PLY and text comments and the E57 root."""
    payloads = fs.NOT_OBJECTS + fs.BROKEN_JSON + fs.WRONG_META
    tallies = {name: Counter() for name in ("LAS VLR", "PLY comments", "text comments", "E57 root")}
    for suffix in (".las", ".laz"):
        for payload in payloads + ["\xff\xfe"]:
            path = fs.las_with_vlr(samples[suffix], payload.encode("utf-8", "surrogateescape"), work / f"m{suffix}")
            tallies["LAS VLR"][fs.outcome(fs.read_and_describe, path)] += 1
    for key, wrong in (("bridgetwin_classes", fs.WRONG_CLASSES), ("bridgetwin_meta", fs.WRONG_META)):
        for payload in fs.NOT_OBJECTS + fs.BROKEN_JSON + wrong:
            for source in (".ply", ".ply ascii"):
                path = fs.ply_with_comment(samples[source], key, payload, work / "m.ply")
                tallies["PLY comments"][fs.outcome(fs.read_and_describe, path)] += 1
            for suffix in (".xyz", ".txt"):
                path = fs.text_with_comment(samples[suffix], key, payload, work / f"m{suffix}")
                tallies["text comments"][fs.outcome(fs.read_and_describe, path)] += 1
    for key, wrong in (("classes", fs.WRONG_CLASSES), ("meta", fs.WRONG_META)):
        for payload in fs.NOT_OBJECTS + fs.BROKEN_JSON + wrong:
            path = fs.e57_with_root(key, payload, work / "m.e57")
            tallies["E57 root"][fs.outcome(fs.read_and_describe, path)] += 1
    return tallies


def sidecars(work: Path) -> Counter:
    from bridgetwin.io.templates import read_template

    tally = Counter()
    for case in fs.sidecar_cases():
        folder = work / "t"
        sidecar = fs.write_template_sample(folder)
        tally[fs.outcome(read_template, fs.write_sidecar_case(sidecar, case))] += 1
    return tally


GROUPS = [f"{kind} flips" for kind in (*fs.CLOUD_SUFFIXES, ".ply ascii")] + [
    "sidecar flips", "IFC axis flips", "cloud shapes", "sidecar shapes", "IFC axis shapes",
]


def run_group(group: str, cases: int, seed: int) -> dict[str, Counter]:
    """The outcomes of one group of cases; its own seeded generator, so a group's cases do
    not depend on the others."""
    from bridgetwin.axis.read import read_alignment
    from bridgetwin.io.templates import read_template

    rng = np.random.default_rng([seed, GROUPS.index(group)])
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        samples = fs.write_cloud_samples(work)
        kind = group.removesuffix(" flips")
        if kind in samples:
            return {group: flips(kind, samples[kind], fs.read_and_describe, cases, rng, work)}
        if group == "sidecar flips":
            sidecar = fs.write_template_sample(work / "template")
            return {group: flips("sidecar", sidecar, read_template, cases, rng, work / "template")}
        if group == "IFC axis flips":
            axis = axis_samples.write_axis_sample(work / "axis.ifc")
            return {group: flips("axis", axis, read_alignment, cases, rng, work)}
        if group == "cloud shapes":
            return {f"{k} shapes": v for k, v in cloud_metadata(work, samples).items()}
        if group == "sidecar shapes":
            return {group: sidecars(work)}
        return {
            group: Counter(
                fs.outcome(read_alignment, axis_samples.write_axis_sample(work / "broken.ifc", brk))
                for brk in axis_samples.AXIS_BREAKS
            )
        }


def run_child(group: str, args) -> dict[str, Counter]:
    """:func:`run_group` in a subprocess under the memory cap, so a case that exhausts the
    memory or hangs ends its group only, counted as 'crashed' or 'hung'."""
    command = [sys.executable, __file__, "--group", group, "--cases", str(args.cases), "--seed", str(args.seed),
               "--memory-gb", str(args.memory_gb)] + (["--keep", str(args.keep)] if args.keep else [])
    try:
        done = subprocess.run(command, capture_output=True, text=True, timeout=args.group_timeout)
    except subprocess.TimeoutExpired:
        return {group: Counter({f"hung (> {args.group_timeout:.0f} s)": 1})}
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or ["no message"])[-1]
        return {group: Counter({f"crashed: {last[:80]}": 1})}
    return {name: Counter(tally) for name, tally in json.loads(done.stdout.strip().splitlines()[-1]).items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=300, help="random mutations per reader")
    parser.add_argument("--seed", type=int, default=12)
    parser.add_argument("--keep", type=Path, help="copy the inputs that did not end cleanly here")
    parser.add_argument("--memory-gb", type=float, default=4.0, help="address space cap of a group")
    parser.add_argument("--group-timeout", type=float, default=900.0, help="seconds a group may take")
    parser.add_argument("--group", choices=GROUPS, help=argparse.SUPPRESS)  # the child's part
    args = parser.parse_args()
    global KEEP
    KEEP = args.keep
    if args.group is not None:
        cap = int(args.memory_gb * 2**30)
        resource.setrlimit(resource.RLIMIT_AS, (cap, cap))
        print(json.dumps(run_group(args.group, args.cases, args.seed)))
        return
    results: dict[str, Counter] = {}
    for group in GROUPS:
        results.update(run_child(group, args))
    table = Table(title=f"reader fuzzing: outcomes per case (seed {args.seed})")
    for column in ("reader / cases", "run", "ok", "clean", "other (type: count)"):
        table.add_column(column)
    for name, tally in results.items():
        other = {k: v for k, v in tally.items() if k not in ("ok", "clean")}
        table.add_row(
            name, str(sum(tally.values())), str(tally["ok"]), str(tally["clean"]),
            ", ".join(f"{k}: {v}" for k, v in sorted(other.items())) or "0",
        )
    Console().print(table)
    RESULTS.mkdir(exist_ok=True)
    out = RESULTS / "fuzz_readers.json"
    out.write_text(json.dumps({"seed": args.seed, "cases": args.cases, "results": results}, indent=2))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
