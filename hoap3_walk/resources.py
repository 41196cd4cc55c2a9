"""Where the package's data files (URDF, config, launch) are, in a source tree or an install."""

from __future__ import annotations

import sys
from pathlib import Path

PACKAGE = "hoap3_walk"
_SOURCE_ROOT = Path(__file__).resolve().parents[1]


def share_directory() -> Path:
    """The folder holding `urdf/` and `config/`.

    That is the source tree when running from it, else the installed `share/hoap3_walk` found
    through the ament index.
    """
    if (_SOURCE_ROOT / "urdf" / "hoap3.urdf").is_file() and (_SOURCE_ROOT / "package.xml").is_file():
        return _SOURCE_ROOT
    installed = Path(sys.prefix) / "share" / PACKAGE  # a venv install, even without AMENT_PREFIX_PATH set
    if (installed / "package.xml").is_file():
        return installed
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory(PACKAGE))


def urdf_path() -> Path:
    """The HOAP-3 URDF shipped with the package."""
    return share_directory() / "urdf" / "hoap3.urdf"


def config_path(name: str) -> Path:
    """A file of the package's `config/` folder, e.g. `config_path("world.yaml")`."""
    return share_directory() / "config" / name
