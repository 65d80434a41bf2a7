"""Configuration helpers every package shares: where the configuration files are, YAML
loading, value checks, and :class:`ConfigError` (no ROS import).

Every loader raises :class:`ConfigError` with a one-line, human-readable reason.
"""
from __future__ import annotations

import copy
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import yaml


class ConfigError(ValueError):
    """A configuration value is missing, of the wrong type or out of range."""


# The source checkout this module runs from, if it does (src/trms_common/trms_common/config.py).
_CHECKOUT = Path(__file__).resolve().parents[3]


def config_dir(package: str = 'trms_plant') -> Path:
    """The ``config/`` folder that holds ``package``'s files (its parameter sets, gains,
    scenarios, ...).

    Looked up in this order: ``$TRMS_CONFIG_DIR`` (one folder for every package: a lab's own
    copy of the tree); the source checkout this module runs from (the project's venv, or a
    symlinked colcon install), ``<repo>/config``; the package's installed share folder, found
    the ROS way (``ament_index_python.get_package_share_directory(package)/config``, on the
    ``AMENT_PREFIX_PATH`` that ``source install/setup.bash`` sets).
    """
    env = os.environ.get('TRMS_CONFIG_DIR')
    if env:
        return Path(env)
    if (_CHECKOUT / 'config' / 'plant').is_dir() and (_CHECKOUT / 'src' / 'trms_plant').is_dir():
        return _CHECKOUT / 'config'
    try:
        from ament_index_python.packages import (PackageNotFoundError,
                                                 get_package_share_directory)
    except ImportError:
        raise ConfigError(f'{package}: not in a source checkout, and ament_index_python is not '
                          'installed to find its share folder') from None
    try:
        return Path(get_package_share_directory(package)) / 'config'
    except (PackageNotFoundError, ValueError):
        raise ConfigError(f'{package}: no installed share folder on AMENT_PREFIX_PATH (source '
                          'the install\'s setup.bash) and no source checkout') from None


_parsed: dict = {}        # path -> ((mtime_ns, size), content): a file read once per change


def load_yaml(path: str | os.PathLike) -> Any:
    """Read a YAML file, turning every failure into a one-line :class:`ConfigError`.

    Each call returns a fresh copy; a file is parsed again only when its modification time or
    size changed (a Monte Carlo study validates thousands of scenarios against the same
    parameter and gain files)."""
    p = Path(path)
    try:
        st = p.stat()
        key, stamp = str(p.resolve()), (st.st_mtime_ns, st.st_size)
        hit = _parsed.get(key)
        if hit is None or hit[0] != stamp:
            with p.open('r', encoding='utf-8') as fh:
                hit = _parsed[key] = (stamp, yaml.safe_load(fh))
        return copy.deepcopy(hit[1])
    except FileNotFoundError:
        raise ConfigError(f'{p}: no such file') from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f' (line {mark.line + 1}, column {mark.column + 1})' if mark else ''
        problem = getattr(exc, 'problem', None) or str(exc).splitlines()[0]
        raise ConfigError(f'{p}: invalid YAML{where}: {problem}') from None
    except OSError as exc:
        raise ConfigError(f'{p}: {exc.strerror}') from None


def as_float(value: Any, name: str, *, minimum: float | None = None,
             maximum: float | None = None, strict_min: bool = False) -> float:
    """Convert ``value`` to a finite float or raise a :class:`ConfigError` naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f'{name}: expected a number, got {value!r}')
    v = float(value)
    if not math.isfinite(v):
        raise ConfigError(f'{name}: must be finite, got {v}')
    if minimum is not None and (v < minimum or (strict_min and v == minimum)):
        rel = '>' if strict_min else '>='
        raise ConfigError(f'{name}: must be {rel} {minimum}, got {v}')
    if maximum is not None and v > maximum:
        raise ConfigError(f'{name}: must be <= {maximum}, got {v}')
    return v


def check_keys(data: Mapping[str, Any], allowed, where: str) -> None:
    """Refuse unknown keys, so that a typo in a YAML file is an error and not a silent default."""
    unknown = sorted(set(data) - set(allowed))
    if unknown:
        raise ConfigError(f'{where}: unknown key(s) {", ".join(unknown)}; '
                          f'allowed: {", ".join(sorted(allowed))}')


@dataclass(frozen=True)
class Limits:
    """A closed interval [low, high] (rad)."""

    low: float
    high: float

    @classmethod
    def parse(cls, value: Any, name: str) -> 'Limits':
        """A (low, high) pair from a two-element list; ConfigError naming ``name`` otherwise."""
        if isinstance(value, Limits):
            return value
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            raise ConfigError(f'{name}: expected [low, high], got {value!r}')
        low, high = (as_float(v, name) for v in value)
        if not low < high:
            raise ConfigError(f'{name}: low must be below high, got [{low}, {high}]')
        return cls(low, high)


def scenario_names() -> list:
    """The scenarios under ``config/scenarios``, by name."""
    return sorted(f.stem for f in (config_dir('trms_bringup') / 'scenarios').glob('*.yaml'))


def scenario_path(name_or_path: str) -> Path:
    """A scenario file from a path, or a name under ``config/scenarios``."""
    p = Path(name_or_path)
    if p.suffix in ('.yaml', '.yml'):
        return p
    folder = config_dir('trms_bringup') / 'scenarios'
    p = folder / f'{name_or_path}.yaml'
    if not p.is_file():
        raise ConfigError(f'unknown scenario {name_or_path!r}; known: '
                          f'{", ".join(scenario_names())}')
    return p
