"""Benchmarks of sheetmj, reported as ratios measured side by side in one run.

    python scripts/bench.py               # every section
    python scripts/bench.py render sweep  # some sections

Machines here are shared and noisy: compare the ratios, not the absolute numbers.
Performance lives here, never in timed tests.
"""

from __future__ import annotations

import sys
from collections.abc import Callable

#: section name -> function printing its measurements (sections add themselves below)
SECTIONS: dict[str, Callable[[], None]] = {}


def main(argv: list[str]) -> int:
    """Run the named sections (all by default)."""
    names = argv or list(SECTIONS)
    unknown = [n for n in names if n not in SECTIONS]
    if unknown:
        print(f"unknown section {unknown[0]!r}; valid: {', '.join(SECTIONS)}", file=sys.stderr)
        return 2
    for name in names:
        print(f"== {name}")
        SECTIONS[name]()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
