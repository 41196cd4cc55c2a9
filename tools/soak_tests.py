#!/usr/bin/env python3
"""Run test modules again and again until one run stalls; then dump every thread's stack of it.

This is the reproducer that caught the Fast DDS teardown deadlock of issue 13 (README, "Known issues"):
the DDS test modules create and destroy nodes in the test process while node processes start and stop
beside it. A run whose output has not grown for `--stall` s is taken as hung: its Python and native
stacks (py-spy) and every thread's backtrace (gdb, when installed) are written to `--out`, and it is
killed. The exit status is 3 when a run hung, 1 when one failed, 0 when all passed.

    .venv/bin/python tools/soak_tests.py --runs 45 test/test_teleop_joy.py test/test_spinning.py
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path


def dump(pid: int, out: Path) -> None:
    """Append every thread's stack of process `pid` to `out` (py-spy, then gdb)."""
    spy = shutil.which("py-spy") or str(Path(sys.executable).parent / "py-spy")
    with out.open("a") as file:
        if Path(spy).exists():
            subprocess.run(
                [spy, "dump", "--native", "--pid", str(pid)], stdout=file, stderr=file, timeout=120, check=False
            )
        if shutil.which("gdb"):
            subprocess.run(
                ["gdb", "-p", str(pid), "-batch", "-ex", "thread apply all bt"],
                stdout=file,
                stderr=file,
                timeout=300,
                check=False,
            )


def run_once(index: int, modules: list[str], stall: float, out: Path) -> str:
    """One pytest run of `modules`; returns "passed", "failed" or "hung"."""
    log = out.with_suffix(f".run{index}.log")
    with log.open("w") as file:
        process = subprocess.Popen(
            [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *modules],
            stdout=file,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        size, last = 0, time.monotonic()
        while process.poll() is None:
            time.sleep(2.0)
            grown = log.stat().st_size
            if grown != size:
                size, last = grown, time.monotonic()
            elif time.monotonic() - last > stall:
                with out.open("a") as report:
                    report.write(f"run {index}: no output for {stall:.0f} s; every thread's stack:\n")
                dump(process.pid, out)
                os.killpg(process.pid, signal.SIGKILL)
                process.wait()
                return "hung"
    if process.returncode == 0:
        log.unlink()
        return "passed"
    return "failed"


def main() -> int:
    """Soak the modules; say how each run ended."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("modules", nargs="+", help="test modules (pytest arguments)")
    parser.add_argument("--runs", type=int, default=45)
    parser.add_argument("--stall", type=float, default=150.0, help="s without output that count as a hang")
    parser.add_argument("--out", type=Path, default=Path("runs/soak/soak.txt"))
    args = parser.parse_args()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    counts = {"passed": 0, "failed": 0, "hung": 0}
    start = time.monotonic()
    for index in range(1, args.runs + 1):
        outcome = run_once(index, args.modules, args.stall, args.out)
        counts[outcome] += 1
        line = f"run {index}: {outcome} ({time.monotonic() - start:.0f} s)"
        print(line, flush=True)
        with args.out.open("a") as report:
            report.write(line + "\n")
    print(f"{counts['passed']} passed, {counts['failed']} failed, {counts['hung']} hung of {args.runs} runs")
    return 3 if counts["hung"] else 1 if counts["failed"] else 0


if __name__ == "__main__":
    sys.exit(main())
