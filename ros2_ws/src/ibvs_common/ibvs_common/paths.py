"""Finding a package's installed share directory (config files), with or without a colcon install."""
from __future__ import annotations

import importlib
from pathlib import Path


def package_share(package: str) -> Path:
    """``share/<package>`` of the ament index when the package is installed by colcon, else the package's
    source folder (the one holding ``package.xml``), as in an editable install."""
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
        try:
            return Path(get_package_share_directory(package))
        except (PackageNotFoundError, OSError):
            pass
    except ImportError:
        pass
    module = importlib.import_module(package)
    source = Path(module.__file__).resolve().parent.parent
    if not (source / "package.xml").is_file():
        raise FileNotFoundError(f"no share directory found for package {package!r}")
    return source
