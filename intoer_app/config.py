"""Settings: documented defaults, overridden by a TOML file, overridden by CLI flags.

Each pipeline part owns a settings dataclass (``FlowParams``, ``PolicySettings``,
``AudioSettings``...); a TOML file has one table per part (``[match]``, ``[policy]``,
``[audio]``, ``[camera]``). Unknown keys are an error rather than silently ignored, so a
typo in the device's config cannot quietly change what the user hears.
"""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path
from typing import Any, TypeVar

from intoer_app.errors import ConfigError

T = TypeVar("T")


def load_toml(path: Path | None) -> dict[str, dict[str, Any]]:
    """Read a settings file; ``None`` means defaults only."""
    if path is None:
        return {}
    path = Path(path)
    try:
        with path.open("rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError(f"{path}: settings file not found") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: invalid TOML ({exc})") from None
    for key, value in data.items():
        if not isinstance(value, dict):
            raise ConfigError(f"{path}: top-level key {key!r} must be a [table]")
    return data


def build(cls: type[T], section: str, table: dict[str, dict[str, Any]],
          overrides: dict[str, Any] | None = None, source: str = "settings") -> T:
    """Instantiate dataclass ``cls`` from defaults + ``table[section]`` + non-None overrides."""
    values = dict(table.get(section, {}))
    values.update({k: v for k, v in (overrides or {}).items() if v is not None})
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(values) - names)
    if unknown:
        raise ConfigError(f"{source}: unknown key(s) in [{section}]: {', '.join(unknown)} "
                          f"(known: {', '.join(sorted(names))})")
    try:
        return cls(**values)
    except (TypeError, ValueError, ConfigError) as exc:
        raise ConfigError(f"{source}: bad value in [{section}]: {exc}") from None


def defaults_toml(sections: dict[str, type]) -> str:
    """Render every section's defaults as TOML (for `intoer config defaults`)."""
    lines: list[str] = []
    for section, cls in sections.items():
        lines.append(f"[{section}]")
        for f in dataclasses.fields(cls):
            default = f.default if f.default is not dataclasses.MISSING else (
                f.default_factory() if f.default_factory is not dataclasses.MISSING else None)
            if default is None:
                lines.append(f"# {f.name} = (unset)")
            elif isinstance(default, bool):
                lines.append(f"{f.name} = {str(default).lower()}")
            elif isinstance(default, (int, float)):
                lines.append(f"{f.name} = {default}")
            elif isinstance(default, str):
                lines.append(f'{f.name} = "{default}"')
            elif isinstance(default, (list, tuple)):
                lines.append(f"{f.name} = {list(default)!r}")
        lines.append("")
    return "\n".join(lines)
