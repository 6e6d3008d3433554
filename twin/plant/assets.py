"""Where the MJCF assets are: inside the installed wheel, or at the top of a source checkout."""

from __future__ import annotations

from pathlib import Path

from twin.errors import ParameterError


def assets_dir() -> Path:
    """The folder holding ``belt_drive.xml`` and ``scene.xml``.

    An installed wheel carries them as ``twin/assets`` (see ``pyproject.toml``);
    an editable install or a checkout finds them in the repository's ``assets/``.
    """
    here = Path(__file__).resolve().parents[1]  # twin/ (this module is twin/plant/assets.py)
    for candidate in (here / "assets", here.parent / "assets"):
        if (candidate / "belt_drive.xml").is_file():
            return candidate
    raise ParameterError("assets", str(here), "a folder with belt_drive.xml (broken install?)")


def asset_path(name: str) -> Path:
    """Path of one asset file, e.g. ``asset_path("scene.xml")``."""
    return assets_dir() / name
