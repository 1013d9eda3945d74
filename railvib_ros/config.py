"""Locating and validating the package's YAML configuration (the single source of defaults).

The config directory is ``$RAILVIB_CONFIG_DIR`` when it is set (a directory that does not exist
is an error, not a reason to use another one); otherwise the first that exists of the ament index
(colcon install or ``pip install .``), ``<sys.prefix>/share/railvib_ros/config`` and the
source tree (editable install). Every loader reports a bad file with one line that names the
file and the key, through :class:`~railvib_ros.errors.ConfigError`.
"""
from __future__ import annotations

import math
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import yaml

from railvib_ros.errors import ConfigError, ParameterRangeError

__all__ = ['at_least', 'at_most', 'check_keys', 'coerce', 'config_dir', 'config_path', 'Field',
           'finite_positive', 'in_range', 'load_preset_file', 'load_yaml', 'non_negative',
           'one_of', 'PACKAGE_NAME', 'pick_preset', 'positive', 'read_yaml', 'validate']

PACKAGE_NAME = 'railvib_ros'


def config_dir() -> Path:
    """Return the directory that holds the package's ``*.yaml`` files.

    Raises:
        ConfigError: ``$RAILVIB_CONFIG_DIR`` is not a directory, or no candidate exists.
    """
    chosen = os.environ.get('RAILVIB_CONFIG_DIR')
    if chosen:
        if not Path(chosen).is_dir():
            raise ConfigError(f'RAILVIB_CONFIG_DIR={chosen}: not a directory')
        return Path(chosen)
    candidates: list[Path] = []
    try:
        from ament_index_python.packages import get_package_share_directory

        candidates.append(Path(get_package_share_directory(PACKAGE_NAME)) / 'config')
    except Exception:  # noqa: BLE001 - not installed in an ament prefix: try the next place
        pass
    candidates.append(Path(sys.prefix) / 'share' / PACKAGE_NAME / 'config')
    candidates.append(Path(__file__).resolve().parent.parent / 'config')
    for candidate in candidates:
        if candidate.is_dir():
            return candidate
    raise ConfigError(f'no config directory found (looked in {", ".join(map(str, candidates))})')


def config_path(name: str) -> Path:
    """Return the path of config file ``name`` (e.g. ``'vehicle.yaml'``) in :func:`config_dir`."""
    return config_dir() / name


def read_yaml(path: Path | str, *, source: str | None = None,
              loader: type[yaml.SafeLoader] = yaml.SafeLoader) -> Any:
    """Read a YAML document; a file that cannot be read or parsed is a one-line
    :class:`ConfigError` starting with ``source`` (default: the path), the one wording of it
    in the package."""
    source = source or str(path)
    try:
        with Path(path).open(encoding='utf-8') as stream:
            return yaml.load(stream, Loader=loader)  # noqa: S506 - a SafeLoader
    except OSError as exc:
        raise ConfigError(f'{source}: cannot read: {exc.strerror}') from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f' at line {mark.line + 1}' if mark is not None else ''
        problem = getattr(exc, 'problem', None)
        raise ConfigError(f'{source}: not valid YAML{where}'
                          + (f': {problem}' if problem else '')) from None


def load_yaml(path: Path | str) -> dict[str, Any]:
    """Read a YAML mapping; any failure becomes a one-line :class:`ConfigError`."""
    data = read_yaml(path)
    if not isinstance(data, dict):
        raise ConfigError(f'{path}: top level must be a mapping')
    return data


@dataclass(frozen=True)
class Field:
    """One key of a config schema: its Python type and an optional check.

    ``check`` returns an error text (e.g. ``'must be > 0'``) or ``None`` when the value is fine.
    """

    kind: type
    check: Callable[[Any], str | None] | None = None
    description: str = ''


def positive(value: float) -> str | None:
    """Check for strictly positive numbers."""
    return None if value > 0 else 'must be > 0'


def finite_positive(name: str, value: Any) -> float:
    """Return ``value`` as a float, or raise :class:`ParameterRangeError` naming ``name``
    unless it is a finite number > 0 (the one wording of this check in the package)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value) or value <= 0.0:
        raise ParameterRangeError(f'{name} must be a finite number > 0 (got {value!r})')
    return float(value)


def non_negative(value: float) -> str | None:
    """Check for numbers >= 0."""
    return None if value >= 0 else 'must be >= 0'


def at_least(low: float) -> Callable[[float], str | None]:
    """Return a check for ``value >= low``."""
    def check(value: float) -> str | None:
        return None if value >= low else f'must be >= {low:g}'
    return check


def at_most(high: float) -> Callable[[float], str | None]:
    """Return a check for ``value <= high``."""
    def check(value: float) -> str | None:
        return None if value <= high else f'must be <= {high:g}'
    return check


def in_range(low: float, high: float) -> Callable[[float], str | None]:
    """Return a check for ``low <= value <= high``."""
    def check(value: float) -> str | None:
        return None if low <= value <= high else f'must be in [{low}, {high}]'
    return check


def one_of(*choices: str) -> Callable[[str], str | None]:
    """Return a check that a string is one of ``choices``."""
    def check(value: str) -> str | None:
        return None if value in choices else f'must be one of {", ".join(choices)}'
    return check


def coerce(value: Any, kind: type, *, item_kind: type = float) -> Any:
    """Return ``value`` as ``kind`` or raise ``TypeError`` with what it must be (ints are
    accepted as floats; a list's items must be ``item_kind``)."""
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise TypeError('must be a number')
        if not math.isfinite(value):
            raise TypeError('must be finite')
        return float(value)
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise TypeError('must be an integer')
        return value
    if kind is bool:
        if not isinstance(value, bool):
            raise TypeError('must be true or false')
        return value
    if kind is str:
        if not isinstance(value, str):
            raise TypeError('must be a string')
        return value
    if kind is list:
        if not isinstance(value, list):
            raise TypeError('must be a list')
        return [coerce(item, item_kind) for item in value]
    raise TypeError(f'unsupported schema type {kind!r}')


def check_keys(data: Any, keys: Sequence[str], *, source: str,
               optional: Sequence[str] = ()) -> None:
    """Check that ``data`` is a mapping with exactly ``keys``, and perhaps ``optional`` ones.

    Raises:
        ConfigError: ``'<source>: <key>: unknown key'`` or ``'… missing key'``.
    """
    if not isinstance(data, dict):
        raise ConfigError(f'{source}: must be a mapping')
    unknown = sorted(set(data) - set(keys) - set(optional), key=str)
    if unknown:
        raise ConfigError(f'{source}: {unknown[0]}: unknown key')
    missing = [key for key in keys if key not in data]
    if missing:
        raise ConfigError(f'{source}: {missing[0]}: missing key')


def load_preset_file(path: Path | str | None, default_name: str, keys: Sequence[str], *,
                     optional: Sequence[str] = ()) -> tuple[Path, dict[str, Any]]:
    """Read a preset file (``path``, or the package's ``default_name``) with exactly ``keys``
    at the top (and perhaps ``optional`` ones), one of them ``presets``, a non-empty mapping.

    Returns:
        The file's path and its mapping.

    Raises:
        ConfigError: one line naming the file and the key.
    """
    source = Path(path) if path is not None else config_path(default_name)
    data = load_yaml(source)
    check_keys(data, keys, source=str(source), optional=optional)
    if not isinstance(data['presets'], dict) or not data['presets']:
        raise ConfigError(f'{source}: presets: must be a non-empty mapping')
    return source, data


def pick_preset(presets: Mapping[str, Any], name: str | None, *, default: str,
                source: Path) -> tuple[str, Any]:
    """Return (name, preset) for ``name``, or for ``default`` when ``name`` is empty.

    Raises:
        ConfigError: for an unknown name, listing the known ones.
    """
    name = name or default
    if name not in presets:
        raise ConfigError(f'{source}: presets: unknown preset {name!r} '
                          f'(known: {", ".join(sorted(presets))})')
    return name, presets[name]


def validate(data: Any, schema: Mapping[str, Field], *, source: str) -> dict[str, Any]:
    """Check a mapping against ``schema``: no unknown or missing key, right types, checks pass.

    Args:
        data: the parsed YAML mapping.
        schema: key -> :class:`Field`.
        source: ``'file: section'`` prefix for the error message.

    Returns:
        A new dict with every value coerced to its schema type.

    Raises:
        ConfigError: one line, ``'<source>: <key>: <reason>'``.
    """
    check_keys(data, tuple(schema), source=source)
    result: dict[str, Any] = {}
    for key, spec in schema.items():
        try:
            value = coerce(data[key], spec.kind)
        except TypeError as exc:
            raise ConfigError(f'{source}: {key}: {exc} (got {data[key]!r})') from None
        problem = spec.check(value) if spec.check is not None else None
        if problem:
            raise ConfigError(f'{source}: {key}: {problem} (got {data[key]!r})')
        result[key] = value
    return result
