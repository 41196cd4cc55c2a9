"""What every benchmark shares: machine description, version, the JSON file and a short table."""

from __future__ import annotations

import json
import os
import platform
import subprocess
from pathlib import Path
from typing import Any

from hoap3_walk import __version__


def machine() -> dict[str, Any]:
    """CPU model and core count of this machine."""
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu_model": model, "cores": os.cpu_count(), "python": platform.python_version()}


def version(module: Path = Path(__file__)) -> str:
    """`git describe` of the source tree this module is in, or the package version when it is installed.

    Only a module of a checkout (`<checkout>/hoap3_walk/bench/common.py`) asks git: an installed copy in a
    checkout's `.venv` would otherwise report the checkout's commit, not the code that ran.
    """
    checkout = module.resolve().parents[2]
    if not (checkout / ".git").exists():
        return __version__
    try:
        out = subprocess.run(
            ["git", "describe", "--always", "--dirty", "--tags"],
            capture_output=True,
            text=True,
            timeout=5,
            cwd=checkout,
            check=False,
        )
        if out.returncode == 0 and out.stdout.strip():
            return out.stdout.strip()
    except (OSError, subprocess.SubprocessError):
        pass
    return __version__


def finish(name: str, result: dict[str, Any], json_path: str | None) -> dict[str, Any]:
    """Add machine and version, write `json_path` (if given) and print the scalar figures as a table."""
    result = {"benchmark": name, **result, "machine": machine(), "version": version()}
    if json_path:
        Path(json_path).parent.mkdir(parents=True, exist_ok=True)
        Path(json_path).write_text(json.dumps(result, indent=2) + "\n")
    width = max((len(k) for k in result), default=10)
    print(f"benchmark {name}")
    for key, value in result.items():
        if isinstance(value, (int, float, str, bool)) or value is None:
            shown = f"{value:.6g}" if isinstance(value, float) else str(value)
            print(f"  {key:<{width}}  {shown}")
    return result
