"""Build and install hoap3_walk's interface packages into the virtual environment, with the PyPI rosidl wheels.

Run with the venv's Python (`make install` does): `.venv/bin/python tools/build_interfaces.py`.

It builds, with CMake from PyPI, each rosidl package as colcon would on a full ROS 2 install
(`cmake -S pkg -B build`, `cmake --build`, `cmake --install`, prefix = the venv):

- `hoap3_walk_msgs/`: the project's messages (docs/interfaces.md);
- `vendor/tf2_msgs/`: tf2_msgs/msg/TFMessage alone, only when no tf2_msgs is importable otherwise (there is
  no tf2_msgs wheel; a full ROS 2 install has the real one).

A package is rebuilt only when its stamp (`<venv>/build/interfaces/<pkg>.stamp`) no longer matches: a
digest of its sources, of this script and its CMake fix, of the Python, the venv's path and the versions of
the installed ROS wheels, CMake and numpy; or when its installed files are missing. Before a rebuild the
files its previous build installed are removed. A C and a C++ compiler (and the Python headers) are the
only things it needs from the system; it checks them before it starts a build and says what to install.

The one quirk of the wheels (see ../shared/references.md, "Custom interfaces"): their `*_msgs` packages
export the wheel builder's Python and numpy include directories; `build_interfaces_wheel_fix.cmake`
replaces them for this build only (the installed wheel files are left untouched).
"""

from __future__ import annotations

import argparse
import hashlib
import importlib.metadata
import importlib.util
import json
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TOOLS = Path(__file__).resolve().parent
SCRIPT = Path(__file__).resolve()
WHEEL_FIX = TOOLS / "build_interfaces_wheel_fix.cmake"
LOG_TAIL = 40  # lines of a failed step's output shown


class BuildError(RuntimeError):
    """A build cannot start or failed: the message says why and what to do."""


@dataclass(frozen=True)
class Package:
    """One rosidl package to build: its name and source directory."""

    name: str
    source: Path


def packages_to_build(root: Path, build_root: Path) -> tuple[list[Package], str]:
    """The packages this install needs, and a note on tf2_msgs (whose is used)."""
    wanted = [Package("hoap3_walk_msgs", root / "hoap3_walk_msgs")]
    elsewhere = tf2_msgs_elsewhere(build_root / "tf2_msgs" / "install_manifest.txt")
    if elsewhere is None:
        wanted.append(Package("tf2_msgs", root / "vendor" / "tf2_msgs"))
        return wanted, "tf2_msgs: no other is installed, so the minimal one of vendor/tf2_msgs (TFMessage) is used"
    return wanted, f"tf2_msgs: using the installed one ({elsewhere})"


def tf2_msgs_elsewhere(own_manifest: Path) -> str | None:
    """Where an importable tf2_msgs is that this script did not install, or None."""
    spec = importlib.util.find_spec("tf2_msgs")
    if spec is None or spec.origin is None:
        return None
    origin = str(Path(spec.origin).resolve())
    if own_manifest.is_file():
        own = {str(Path(line).resolve()) for line in own_manifest.read_text().splitlines() if line}
        if origin in own:
            return None
    return origin


def site_packages(prefix: Path) -> Path:
    """Where rosidl installs the Python packages under `prefix` (ament's PYTHON_INSTALL_DIR)."""
    return prefix / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}" / "site-packages"


def installed(package: Package, prefix: Path) -> bool:
    """True when the package's index marker, definitions and Python module are in `prefix`."""
    return all(
        p.is_file()
        for p in (
            prefix / "share" / "ament_index" / "resource_index" / "packages" / package.name,
            prefix / "share" / package.name / "package.xml",
            site_packages(prefix) / package.name / "msg" / "__init__.py",
        )
    )


def tool_versions() -> list[str]:
    """`name==version` of the installed distributions the generated code depends on, sorted."""
    found = set()
    for dist in importlib.metadata.distributions():
        name = (dist.metadata["Name"] or "").lower()
        if name.startswith("ros-") or name in ("cmake", "numpy"):
            found.add(f"{name}=={dist.version}")
    return sorted(found)


def digest(package: Package, prefix: Path, tools: Path = TOOLS) -> str:
    """A digest of everything a package's build depends on (see the module docstring)."""
    h = hashlib.sha256()

    def add(label: str, data: bytes) -> None:
        h.update(f"{label}\0{len(data)}\0".encode())
        h.update(data)

    if not package.source.is_dir():
        raise BuildError(f"{package.name}: no source directory {package.source}")
    for path in sorted(p for p in package.source.rglob("*") if p.is_file()):
        add(f"source:{path.relative_to(package.source).as_posix()}", path.read_bytes())
    for path in (tools / SCRIPT.name, tools / WHEEL_FIX.name):
        add(f"tool:{path.name}", path.read_bytes())
    add("python", sys.version.encode())
    add("prefix", str(prefix).encode())
    add("wheels", "\n".join(tool_versions()).encode())
    return h.hexdigest()


def stamp_path(build_root: Path, package: Package) -> Path:
    """The stamp file of a package's last successful build."""
    return build_root / f"{package.name}.stamp"


def why_stale(package: Package, prefix: Path, build_root: Path, tools: Path = TOOLS) -> str | None:
    """Why the package must be built again, or None when its installed build is up to date."""
    stamp = stamp_path(build_root, package)
    if not stamp.is_file():
        return "never built in this environment"
    try:
        recorded = json.loads(stamp.read_text()).get("digest")
    except (OSError, ValueError, AttributeError):
        return "its stamp is unreadable"
    if recorded != digest(package, prefix, tools):
        return "its sources, the build script or the ROS wheels changed"
    if not installed(package, prefix):
        return "installed files are missing"
    return None


def find_tool(variable: str, names: tuple[str, ...]) -> str | None:
    """The compiler named by the environment `variable`, else the first of `names` on PATH."""
    given = os.environ.get(variable, "").split()
    if given:
        return shutil.which(given[0])
    for name in names:
        found = shutil.which(name)
        if found:
            return found
    return None


def check_toolchain() -> tuple[str, str]:
    """The C and C++ compilers, checked by compiling a line each; the Python headers. BuildError if not."""
    install = (
        "install a C and C++ compiler (Debian/Ubuntu: `apt-get install build-essential`; Fedora: "
        "`dnf install gcc gcc-c++`), or name them in CC and CXX"
    )
    cc = find_tool("CC", ("cc", "gcc", "clang"))
    cxx = find_tool("CXX", ("c++", "g++", "clang++"))
    missing = []
    for variable, language, names, tool in (
        ("CC", "C", "cc, gcc, clang", cc),
        ("CXX", "C++", "c++, g++, clang++", cxx),
    ):
        if tool is None:
            given = os.environ.get(variable, "").strip()
            missing.append(
                f"a {language} compiler ({variable}={given!r} is not on PATH)"
                if given
                else f"a {language} compiler ({names})"
            )
    if missing:
        raise BuildError(f"building the message packages needs {' and '.join(missing)}: {install}")
    assert cc is not None and cxx is not None
    with tempfile.TemporaryDirectory() as scratch:
        for compiler, name, text in (
            (cc, "probe.c", "#include <stdlib.h>\nint main(void) { return 0; }\n"),
            (cxx, "probe.cpp", "#include <vector>\nint main() { return 0; }\n"),
        ):
            source = Path(scratch) / name
            source.write_text(text)
            result = subprocess.run(
                [compiler, "-c", str(source), "-o", str(source.with_suffix(".o"))], capture_output=True, text=True
            )
            if result.returncode != 0:
                raise BuildError(f"{compiler} cannot compile a one-line {name}: {result.stderr.strip()}\n{install}")
    header = Path(sysconfig.get_paths()["include"]) / "Python.h"
    if not header.is_file():
        raise BuildError(
            f"building the message packages needs the Python headers ({header} is missing): "
            "install them (Debian/Ubuntu: `apt-get install python3-dev`, for this Python's version)"
        )
    return cc, cxx


def cmake_executable(prefix: Path) -> str:
    """The venv's CMake (the PyPI `cmake` wheel); BuildError when it is not installed."""
    cmake = prefix / "bin" / "cmake"
    if not cmake.is_file():
        raise BuildError(
            f"{cmake} is missing: install the pinned dependencies first "
            "(`pip install -r requirements.txt -c constraints.txt`, as `make venv` does)"
        )
    return str(cmake)


def remove_previous_install(manifest: Path, prefix: Path) -> int:
    """Delete the files a previous build installed (its install_manifest.txt) inside `prefix`; how many."""
    if not manifest.is_file():
        return 0
    removed = 0
    root = prefix.resolve()
    for line in manifest.read_text().splitlines():
        path = Path(line)
        if line and path.is_file() and path.resolve().is_relative_to(root):
            path.unlink()
            removed += 1
    return removed


def run_step(command: list[str], log: Path, env: dict[str, str], what: str) -> None:
    """Run one build step, its output appended to `log`; BuildError with the output's tail on failure."""
    with log.open("a") as stream:
        stream.write(f"\n$ {' '.join(command)}\n")
        stream.flush()
        result = subprocess.run(command, stdout=stream, stderr=subprocess.STDOUT, env=env)
    if result.returncode != 0:
        tail = "\n".join(log.read_text(errors="replace").splitlines()[-LOG_TAIL:])
        raise BuildError(f"{what} failed (status {result.returncode}); the last lines of {log}:\n{tail}")


def build(
    package: Package, prefix: Path, build_root: Path, jobs: int, compilers: tuple[str, str], tools: Path = TOOLS
) -> float:
    """Configure, build and install one package into `prefix`; the wall time it took (s)."""
    import numpy  # the venv's, whose headers the Python extension is compiled against

    start = time.monotonic()
    build_dir = build_root / package.name
    log = build_root / f"{package.name}.log"
    stamp_path(build_root, package).unlink(missing_ok=True)
    remove_previous_install(build_dir / "install_manifest.txt", prefix)
    shutil.rmtree(build_dir, ignore_errors=True)
    log.write_text(f"building {package.name} from {package.source} into {prefix}\n")
    env = dict(
        os.environ,
        AMENT_PREFIX_PATH=str(prefix),
        CMAKE_PREFIX_PATH=str(prefix),
        CC=compilers[0],
        CXX=compilers[1],
        PATH=f"{prefix / 'bin'}{os.pathsep}{os.environ.get('PATH', '')}",
    )
    cmake = cmake_executable(prefix)
    run_step(
        [
            cmake,
            "-S",
            str(package.source),
            "-B",
            str(build_dir),
            f"-DCMAKE_INSTALL_PREFIX={prefix}",
            f"-DCMAKE_PREFIX_PATH={prefix}",
            f"-DPython3_EXECUTABLE={sys.executable}",
            "-DBUILD_TESTING=OFF",
            "-DCMAKE_BUILD_TYPE=Release",
            f"-DCMAKE_PROJECT_INCLUDE={tools / WHEEL_FIX.name}",
            f"-DHOAP3_PYTHON_INCLUDE_DIR={sysconfig.get_paths()['include']}",
            f"-DHOAP3_NUMPY_INCLUDE_DIR={numpy.get_include()}",
        ],
        log,
        env,
        f"{package.name}: cmake configure",
    )
    run_step([cmake, "--build", str(build_dir), "--parallel", str(jobs)], log, env, f"{package.name}: build")
    run_step([cmake, "--install", str(build_dir)], log, env, f"{package.name}: install")
    if not installed(package, prefix):
        raise BuildError(f"{package.name}: the install finished but its files are not in {prefix} (see {log})")
    stamp = {"digest": digest(package, prefix, tools), "built": time.time()}
    stamp_path(build_root, package).write_text(json.dumps(stamp))
    return time.monotonic() - start


def main(argv: list[str] | None = None) -> int:
    """Build what is stale; 0 when everything is installed and up to date, 1 with the reason otherwise."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n", 1)[0])
    parser.add_argument("--force", action="store_true", help="rebuild even when up to date")
    parser.add_argument("--status", action="store_true", help="only say what is up to date and what would be built")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="parallel compile jobs")
    parser.add_argument("--source-root", type=Path, default=ROOT, help=argparse.SUPPRESS)  # tests: a copy
    parser.add_argument(
        "--check-toolchain",
        action="store_true",
        help="only check the compilers and Python headers a build needs (any Python)",
    )
    args = parser.parse_args(argv)
    if args.check_toolchain:
        try:
            cc, cxx = check_toolchain()
        except BuildError as error:
            print(f"build_interfaces: {error}", file=sys.stderr)
            return 1
        print(f"interfaces: compilers {cc} and {cxx}, Python headers of {sys.executable}: fine")
        return 0
    prefix = Path(sys.prefix)
    if sys.prefix == sys.base_prefix:
        print(f"build_interfaces: run it with the virtual environment's Python, not {sys.executable}", file=sys.stderr)
        return 1
    build_root = prefix / "build" / "interfaces"
    tools = args.source_root / "tools"
    try:
        wanted, note = packages_to_build(args.source_root, build_root)
        stale = [(p, "--force") if args.force else (p, why_stale(p, prefix, build_root, tools)) for p in wanted]
        todo = [(p, why) for p, why in stale if why is not None]
        for package, why in stale:
            print(f"interfaces: {package.name} " + (f"to build: {why}" if why else "up to date"))
        print(f"interfaces: {note}")
        if args.status or not todo:
            return 0
        compilers = check_toolchain()
        build_root.mkdir(parents=True, exist_ok=True)
        for package, _ in todo:
            print(f"interfaces: building {package.name} (log: {build_root / package.name}.log) ...", flush=True)
            seconds = build(package, prefix, build_root, max(1, args.jobs), compilers, tools)
            print(f"interfaces: {package.name} built and installed in {seconds:.1f} s")
    except BuildError as error:
        print(f"build_interfaces: {error}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
