"""Where the package's own data lives: ``schemas/`` and ``pipeline/`` of the source tree.

Both folders install as the data packages ``durumi_fdi.schemas`` and ``durumi_fdi.pipeline``
(see ``pyproject.toml``), so the same paths work from a checkout and from an installed wheel.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def _folder(package: str, source_name: str) -> Path:
    try:
        return Path(str(resources.files(package)))
    except ModuleNotFoundError:  # running from a source tree without installing
        return Path(__file__).resolve().parents[2] / source_name


def schemas_dir() -> Path:
    """The folder holding ``msg/*.msg``."""
    return _folder("durumi_fdi.schemas", "schemas")


def pipeline_dir() -> Path:
    """The folder holding stage parameters, aircraft, campaigns and reference tables."""
    return _folder("durumi_fdi.pipeline", "pipeline")


def aircraft_file(name_or_path: str | Path) -> Path:
    """Resolve ``"durumi2"`` to ``pipeline/aircraft/durumi2.toml``; a path is returned as is."""
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        return p
    return pipeline_dir() / "aircraft" / f"{name_or_path}.toml"
