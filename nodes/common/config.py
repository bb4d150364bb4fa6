"""Load nested ``*Config`` dataclasses from plain mappings (YAML, ROS params, CLI flags).

Every component owns a frozen dataclass with defaults and a ``validate`` hook; this module
turns a mapping into that dataclass, names the dotted field at fault on any error, and
merges overrides onto defaults. It has no ROS and no I/O besides reading a YAML file.
"""

from __future__ import annotations

import dataclasses
import json
import math
import typing
from pathlib import Path
from typing import Any, Callable, Dict, Mapping, Sequence, Tuple, Type, TypeVar

import yaml

from nodes.common.errors import ConfigError

T = TypeVar("T")


def require(condition: bool, field: str, message: str) -> None:
    """Raise :class:`ConfigError` naming ``field`` unless ``condition`` holds."""
    if not condition:
        raise ConfigError(f"{field}: {message}")


def require_linear_errors(gain: Sequence[float], offset_mm: Sequence[float]) -> None:
    """Four range channels' ``gain`` (positive) and ``offset_mm`` (finite), or ConfigError."""
    require(
        len(tuple(gain)) == 4 and all(math.isfinite(g) and g > 0 for g in gain),
        "gain",
        f"must be 4 positive numbers (sensors 0..3), got {gain!r}",
    )
    require(
        len(tuple(offset_mm)) == 4 and all(math.isfinite(o) for o in offset_mm),
        "offset_mm",
        f"must be 4 numbers [mm] (sensors 0..3), got {offset_mm!r}",
    )


def linear_identity(gain: Sequence[float], offset_mm: Sequence[float]) -> bool:
    """Whether ``gain`` / ``offset_mm`` (require_linear_errors) change nothing."""
    return tuple(gain) == (1.0,) * 4 and tuple(offset_mm) == (0.0,) * 4


def require_positive(value: float, field: str) -> None:
    require(math.isfinite(value) and value > 0, field, f"must be a positive number, got {value!r}")


def require_non_negative(value: float, field: str) -> None:
    require(math.isfinite(value) and value >= 0, field, f"must be >= 0, got {value!r}")


def require_probability(value: float, field: str) -> None:
    require(0.0 <= value <= 1.0, field, f"must be a probability in [0, 1], got {value!r}")


def require_range(low: float, high: float, field: str) -> None:
    require(
        math.isfinite(low) and math.isfinite(high) and low <= high,
        field,
        f"must be [low, high] with low <= high, got [{low!r}, {high!r}]",
    )


# Declarative field rules: a field declared ``x: float = positive(1.0)`` is checked by
# ``check_fields(self)`` (in the dataclass's __post_init__), with the error naming the field.
def _span(value: Any, name: str) -> None:
    require_range(value[0], value[1], name)


def _at_least_one(value: Any, name: str) -> None:
    require(value >= 1, name, f"must be >= 1, got {value!r}")


_RULES: Dict[str, Callable[[Any, str], None]] = {
    "positive": require_positive,
    "non_negative": require_non_negative,
    "probability": require_probability,
    "span": _span,
    "at_least_one": _at_least_one,
}


def _ruled(rule: str, default: Any) -> Any:
    return dataclasses.field(default=default, metadata={"rule": rule})


def positive(default: float) -> Any:
    """A field that must be a finite number > 0."""
    return _ruled("positive", default)


def non_negative(default: float) -> Any:
    """A field that must be a finite number >= 0."""
    return _ruled("non_negative", default)


def probability(default: float) -> Any:
    """A field that must lie in [0, 1]."""
    return _ruled("probability", default)


def span(default: Any) -> Any:
    """A (low, high) field with low <= high, both finite."""
    return _ruled("span", default)


def at_least_one(default: int) -> Any:
    """An integer field that must be >= 1."""
    return _ruled("at_least_one", default)


def check_fields(config: Any) -> None:
    """Apply every declared field rule of a config dataclass (ConfigError names the field)."""
    for f in dataclasses.fields(config):
        rule = f.metadata.get("rule")
        if rule is not None:
            _RULES[rule](getattr(config, f.name), f.name)


def _convert_scalar(value: Any, kind: type, field: str) -> Any:
    if kind is bool:
        require(isinstance(value, bool), field, f"must be true or false, got {value!r}")
        return value
    if kind is float:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        require(ok, field, f"must be a number, got {value!r}")
        require(math.isfinite(float(value)), field, f"must be finite, got {value!r}")
        return float(value)
    if kind is int:
        ok = isinstance(value, int) and not isinstance(value, bool)
        require(ok, field, f"must be an integer, got {value!r}")
        return value
    if kind is str:
        require(isinstance(value, str), field, f"must be a string, got {value!r}")
        return value
    raise TypeError(f"unsupported config field type {kind!r} for {field}")


def _convert(value: Any, kind: Any, field: str) -> Any:
    if dataclasses.is_dataclass(kind) and isinstance(kind, type):
        return from_mapping(kind, value, field)
    origin = typing.get_origin(kind)
    if origin is tuple:
        args = typing.get_args(kind)
        require(isinstance(value, (list, tuple)), field, f"must be a list, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(v, args[0], f"{field}[{i}]") for i, v in enumerate(value))
        require(len(value) == len(args), field, f"must have {len(args)} items, got {value!r}")
        return tuple(_convert(v, a, f"{field}[{i}]") for i, (v, a) in enumerate(zip(value, args)))
    return _convert_scalar(value, kind, field)


def from_mapping(cls: Type[T], data: Any, prefix: str = "") -> T:
    """Build dataclass ``cls`` from ``data``; missing keys keep their defaults.

    Unknown keys and bad values raise :class:`ConfigError` naming the dotted field.
    """
    where = prefix or cls.__name__
    if data is None:
        data = {}
    require(isinstance(data, Mapping), where, f"must be a mapping, got {data!r}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(data) - set(fields))
    if unknown:
        name = f"{prefix}.{unknown[0]}" if prefix else str(unknown[0])
        raise ConfigError(f"{name}: unknown field (known: {', '.join(sorted(fields))})")
    values: Dict[str, Any] = {}
    for name, value in data.items():
        dotted = f"{prefix}.{name}" if prefix else name
        values[name] = _convert(value, hints[name], dotted)
    try:
        built = cls(**values)
    except ConfigError as err:
        if prefix:
            raise ConfigError(f"{prefix}.{err}") from err
        raise
    return built


def to_mapping(config: Any) -> Dict[str, Any]:
    """The plain-dict form of a config dataclass (tuples become lists)."""
    raw = dataclasses.asdict(config)
    result = json.loads(json.dumps(raw))
    assert isinstance(result, dict)
    return result


def merge(base: Mapping[str, Any], override: Mapping[str, Any]) -> Dict[str, Any]:
    """Deep-merge ``override`` onto ``base`` (mappings merge, everything else replaces)."""
    merged: Dict[str, Any] = dict(base)
    for key, value in override.items():
        if isinstance(value, Mapping) and isinstance(merged.get(key), Mapping):
            merged[key] = merge(merged[key], value)
        else:
            merged[key] = value
    return merged


def read_yaml(path: Path) -> Dict[str, Any]:
    """Read a YAML mapping; a missing file or a syntax error names the file."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as err:
        raise ConfigError(f"{path}: cannot read config file ({err.strerror})") from err
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise ConfigError(f"{path}: not valid YAML ({err})") from err
    if data is None:
        return {}
    require(isinstance(data, dict), str(path), "must hold a mapping at the top level")
    result: Dict[str, Any] = data
    return result


def config_hash(config: Any) -> str:
    """A short, stable hash of a config dataclass (trial metadata, provenance)."""
    import hashlib

    text = json.dumps(to_mapping(config), sort_keys=True)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


BASE_KEY = "base"  # a config file's key naming the config file it builds on


def read_config_yaml(path: Path, _seen: Tuple[Path, ...] = ()) -> Dict[str, Any]:
    """A config file's overrides: its mapping on top of the one its ``base:`` names (a path
    relative to the file; that one may have a base of its own), e.g. a robot profile with
    a run's own changes beside it. A base that does not load, or a cycle, names the file."""
    path = Path(path)
    key = path.resolve()
    require(key not in _seen, str(path), f"{BASE_KEY}: files include each other in a cycle")
    data = read_yaml(path)
    base = data.pop(BASE_KEY, None)
    if base is None:
        return data
    require(isinstance(base, str) and base != "", f"{path}: {BASE_KEY}", "must be a file path")
    try:
        under = read_config_yaml(path.parent / base, (*_seen, key))
    except ConfigError as err:
        raise ConfigError(f"{path}: {BASE_KEY}: {err}") from err
    return merge(under, data)
