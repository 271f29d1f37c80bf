"""Samples of program output in README.md and docs/*.md, made by running the program.

Each sample (in README.md or a docs/ page) follows a marker line ``<!-- sample: NAME -->``;
the sample is the fenced block (or the table) right after it. This script produces every
sample by running what the README says (``slipmj demo`` then ``slipmj inspect``, the sweep's
Parquet schema, ...) and either checks the README (default: exit 1 and a diff where a sample
drifted) or rewrites it:

    .venv/bin/python scripts/readme_samples.py            # check (tests/test_readme.py does)
    .venv/bin/python scripts/readme_samples.py --write    # update the pages
"""

from __future__ import annotations

import argparse
import difflib
import os
import re
import subprocess
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = (README, *sorted((ROOT / "docs").glob("*.md")))  # pages that may hold samples
MARKER = re.compile(r"^<!-- sample: ([\w-]+) -->$")


def _slipmj(*args: str, cwd: Path) -> str:
    done = subprocess.run([sys.executable, "-m", "slipmj", *args], cwd=cwd, text=True,
                          capture_output=True, timeout=600,
                          env={**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")})
    if done.returncode != 0:
        raise RuntimeError(f"slipmj {' '.join(args)} failed:\n{done.stderr}")
    return done.stdout


def inspect_demo() -> str:
    """``slipmj demo --out demo-out`` then ``slipmj inspect demo-out/run.mcap --rows 4``. The
    video is cut to one small frame: it does not change the run or its log, only the time."""
    with tempfile.TemporaryDirectory() as tmp:
        _slipmj("demo", "--out", "demo-out", "--size", "160x120", "--video-duration", "0.01",
                cwd=Path(tmp))
        text = _slipmj("inspect", "demo-out/run.mcap", "--rows", "4", cwd=Path(tmp))
    return "```text\n" + text.rstrip("\n") + "\n```"


def sweep_columns() -> str:
    """The sweep's Parquet columns with their types and units, from the schema it writes."""
    from slipmj.sweep.store import SCHEMA

    lines = ["| column | type | unit | meaning |", "|---|---|---|---|"]
    for field in SCHEMA:
        unit = field.metadata[b"unit"].decode() or "-"
        kind = "dictionary<string>" if str(field.type).startswith("dictionary") \
            else str(field.type)
        lines.append(f"| `{field.name}` | {kind} | {unit} | "
                     f"{field.metadata[b'description'].decode()} |")
    return "\n".join(lines)


SAMPLES: dict[str, Callable[[], str]] = {"inspect-demo": inspect_demo,
                                        "sweep-columns": sweep_columns}


def _blocks(lines: list[str]) -> list[tuple[str, int, int]]:
    """(name, first line, end line) of each sample in README lines (end exclusive)."""
    found = []
    for i, line in enumerate(lines):
        match = MARKER.match(line.strip())
        if not match:
            continue
        start = i + 1
        if lines[start].startswith("```"):
            end = next(j for j in range(start + 1, len(lines)) if lines[j].startswith("```"))
            end += 1
        else:
            end = next((j for j in range(start, len(lines)) if not lines[j].strip()),
                       len(lines))
        found.append((match.group(1), start, end))
    return found


# Dependencies' versions in a sample (``mujoco 4.1.0``) are what was installed when it was
# written; a fresh install may resolve a newer one, which is no drift of slipmj's output.
_DEPENDENCY_VERSION = re.compile(r"\b(mujoco) \d+(\.\d+)+")


def _comparable(lines: list[str]) -> list[str]:
    return [_DEPENDENCY_VERSION.sub(r"\1 <version>", line) for line in lines]


def check(write: bool = False, names: list[str] | None = None) -> list[str]:
    """Regenerate the samples (all, or ``names``) in README.md and the docs/ pages; return a
    diff per drifted sample (and rewrite the page if ``write``)."""
    drift = []
    for page in DOCS:
        lines = page.read_text().splitlines()
        changed = False
        for name, start, end in reversed(_blocks(lines)):
            if names is not None and name not in names:
                continue
            if name not in SAMPLES:
                drift.append(f"{page.name} marker names an unknown sample {name!r}")
                continue
            new = SAMPLES[name]().splitlines()
            if _comparable(new) != _comparable(lines[start:end]):
                drift.append("\n".join(difflib.unified_diff(
                    lines[start:end], new, f"{page.name} ({name})", f"{name} now",
                    lineterm="")))
                lines[start:end] = new
                changed = True
        if write and changed:
            page.write_text("\n".join(lines) + "\n")
    return drift


def markers() -> list[str]:
    """The sample names marked in README.md and the docs/ pages."""
    return [name for page in DOCS for name, _, _ in _blocks(page.read_text().splitlines())]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", action="store_true", help="rewrite the pages")
    parser.add_argument("names", nargs="*", help=f"samples to do (default all: "
                                                  f"{', '.join(SAMPLES)})")
    args = parser.parse_args()
    drift = check(write=args.write, names=args.names or None)
    for d in drift:
        print(d)
    if drift and not args.write:
        print(f"{len(drift)} README sample(s) differ from what the program prints; rerun "
              "with --write", file=sys.stderr)
        return 1
    print("README samples " + ("updated" if drift else "match the program"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
