"""Named sequence specs shipped with horizon-bench (TOML files in this folder)."""

from __future__ import annotations

from pathlib import Path

from horizon_bench.core.errors import InvalidParameterError

HERE = Path(__file__).resolve().parent


def preset_names() -> list[str]:
    """Names of the bundled presets."""
    return sorted(p.stem for p in HERE.glob("*.toml"))


def preset_path(name: str) -> Path:
    """The TOML file of preset ``name``."""
    path = HERE / f"{name}.toml"
    if not path.is_file():
        raise InvalidParameterError("preset", name, f"must be one of {', '.join(preset_names())}")
    return path
