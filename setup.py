"""Install hoap3_walk so that `ros2 run hoap3_walk <node>` finds it, from pip or colcon.

pip puts console scripts in `bin/` and ignores setup.cfg's `install_scripts`, so the node launchers in
`scripts/lib/` are installed as data files into `<prefix>/lib/hoap3_walk/`, next to the ament index
marker and `share/hoap3_walk/`. colcon uses the same data files.

`install_requires` are the runtime dependencies of requirements.txt (its first block, above "# tests
and tools"), so that a bare `pip install .` gives a working package; `make install` installs them
itself, pinned by constraints.txt, and installs the package with `--no-deps`.
"""

from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "hoap3_walk"
NODES = sorted(p.name for p in Path("scripts/lib").iterdir() if p.is_file())
RUNTIME_END = "# tests and tools"


def runtime_requirements(path: str = "requirements.txt") -> list[str]:
    """The pinned runtime requirements: requirements.txt's lines above RUNTIME_END, comments dropped."""
    lines = Path(path).read_text().splitlines()
    if RUNTIME_END not in lines:
        raise SystemExit(f"{path}: no line {RUNTIME_END!r} ends the runtime requirements")
    wanted = [line.split("#", 1)[0].strip() for line in lines[: lines.index(RUNTIME_END)]]
    return [line for line in wanted if line]


def tree(source: str, target: str) -> list[tuple[str, list[str]]]:
    """Data-file entries that copy the files under `source` to `share/hoap3_walk/target`."""
    entries = []
    for folder in sorted({str(Path(p).parent) for p in glob(f"{source}/**/*", recursive=True) if Path(p).is_file()}):
        relative = Path(folder).relative_to(source)
        files = sorted(str(p) for p in Path(folder).iterdir() if p.is_file())
        entries.append((str(Path("share", PACKAGE, target, relative)), files))
    return entries


setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"lib/{PACKAGE}", [f"scripts/lib/{name}" for name in NODES]),
        *tree("urdf", "urdf"),
        *tree("config", "config"),
        *tree("launch", "launch"),
    ],
    install_requires=runtime_requirements(),
    zip_safe=False,
    maintainer="hoap3_walk maintainers",
    maintainer_email="hoap3_walk@example.com",
    description="HOAP-3 walking gait generation with foot placement control, balance and clearance paths",
    license="Apache-2.0",
    entry_points={"console_scripts": ["hoap3-walk = hoap3_walk.cli:main"]},
)
