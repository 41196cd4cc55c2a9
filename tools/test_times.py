"""Where a test run's minutes went: seconds per test module from pytest's JUnit report, longest first.

    python tools/test_times.py [.venv/last-test-run.xml]

`make test` writes the report (`TEST_REPORT`); a module's time is the sum of its tests' (set-up and
teardown included, as pytest's JUnit report counts them).
"""

from __future__ import annotations

import sys
import xml.etree.ElementTree as ET
from collections import defaultdict
from pathlib import Path


def module_seconds(report: Path) -> dict[str, float]:
    """Seconds (s) per test module (`classname` up to the module) in JUnit report `report`."""
    totals: dict[str, float] = defaultdict(float)
    for case in ET.parse(report).getroot().iter("testcase"):
        parts = case.get("classname", "").split(".")
        module = next((p for p in parts if p.startswith("test_")), case.get("classname", "?"))
        totals[module] += float(case.get("time", "0"))
    return dict(sorted(totals.items(), key=lambda kv: -kv[1]))


def main(argv: list[str]) -> int:
    """Print the seconds per module of the report named in argv[1] (default `.venv/last-test-run.xml`)."""
    report = Path(argv[1] if len(argv) > 1 else ".venv/last-test-run.xml")
    if not report.is_file():
        print(f"no JUnit report at {report} (make test writes one)", file=sys.stderr)
        return 1
    totals = module_seconds(report)
    whole = sum(totals.values())
    for module, seconds in totals.items():
        print(f"{seconds:8.1f} s  {100 * seconds / whole:5.1f} %  {module}")
    print(f"{whole:8.1f} s  total")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
