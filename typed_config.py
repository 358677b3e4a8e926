"""Typed configs: nested dataclasses loaded from YAML, with dotted command-line overrides.

Every command's settings are nested dataclasses (render, train, convert, pose train). This module turns a YAML
mapping into such a dataclass and rejects what does not fit: an unknown key is an error that names the key, the
file, and the closest valid key; a value of the wrong type is an error that names the key and both types. Nothing
here knows about any particular config.

One dialect for every command: a YAML file (`--config FILE`), then `--section.key=value` on the command line (the
value is YAML: `--post.unwrap=false`, `--camera.eye=[2,0,1.5]`). A file may start from another with
`base: other.yaml` (relative to the file; its keys are merged in, the file's own win, sections merged key by key).
"""

from __future__ import annotations

import contextlib
import dataclasses
import difflib
import types
import typing
from pathlib import Path
from typing import Any, TypeVar

import yaml

T = TypeVar("T")


class ConfigError(ValueError):
    """A config file or override that does not match its dataclass."""


def _closest(name: str, choices: list[str]) -> str:
    match = difflib.get_close_matches(name, choices, n=1, cutoff=0.0)
    return f" (closest valid key: '{match[0]}')" if match else ""


def _coerce(value: Any, hint: Any, where: str) -> Any:
    """Return `value` as type `hint`, or raise ConfigError naming `where`."""
    origin = typing.get_origin(hint)
    if dataclasses.is_dataclass(hint):
        if not isinstance(value, dict):
            raise ConfigError(f"{where}: expected a mapping for {hint.__name__}, found {type(value).__name__}")
        return from_dict(hint, value, where)
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(hint)
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _coerce(value, arg, where)
            except ConfigError as exc:
                errors.append(str(exc))
        raise ConfigError(errors[0] if errors else f"{where}: cannot read {value!r}")
    if origin in (list, tuple):
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{where}: expected a list, found {type(value).__name__} {value!r}")
        args = typing.get_args(hint)
        if origin is tuple and args and args[-1] is not Ellipsis:
            if len(args) != len(value):
                raise ConfigError(f"{where}: expected {len(args)} values, found {len(value)}")
            return tuple(_coerce(v, a, f"{where}[{i}]") for i, (a, v) in enumerate(zip(args, value, strict=True)))
        inner = args[0] if args else Any
        items = [_coerce(v, inner, f"{where}[{i}]") for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items
    if origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(f"{where}: expected a mapping, found {type(value).__name__}")
        _, vt = typing.get_args(hint) or (Any, Any)
        return {k: _coerce(v, vt, f"{where}.{k}") for k, v in value.items()}
    if origin is typing.Literal:
        allowed = typing.get_args(hint)
        if value not in allowed:
            raise ConfigError(f"{where}: expected one of {list(allowed)}, found {value!r}")
        return value
    if hint is Any:
        return value
    if hint is float:
        if isinstance(value, str):  # YAML 1.1 reads 1e-3 (no dot) as a string: take it as the number it spells
            with contextlib.suppress(ValueError):
                value = float(value)
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{where}: expected a number, found {type(value).__name__} {value!r}")
        return float(value)
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, found {type(value).__name__} {value!r}")
        return value
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true or false, found {type(value).__name__} {value!r}")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, found {type(value).__name__} {value!r}")
        return value
    return value


def from_dict(cls: type[T], data: dict[str, Any], where: str = "config") -> T:
    """Build dataclass `cls` from `data`; unknown keys and wrong types raise ConfigError."""
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    hints = typing.get_type_hints(cls)
    kwargs = {}
    for key, value in data.items():
        if key not in fields:
            raise ConfigError(f"{where}: unknown key '{key}'{_closest(key, list(fields))}")
        kwargs[key] = _coerce(value, hints[key], f"{where}.{key}")
    try:
        obj = cls(**kwargs)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{where}: {exc}") from exc
    return obj


def to_dict(obj: Any) -> Any:
    """A plain, YAML- and JSON-safe copy of a config dataclass (tuples become lists)."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, list | tuple):
        return [to_dict(v) for v in obj]
    if isinstance(obj, dict):
        return {k: to_dict(v) for k, v in obj.items()}
    return obj


def apply_overrides(data: dict[str, Any], overrides: list[str], cls: type) -> dict[str, Any]:
    """Apply `section.key=value` overrides (values parsed as YAML) to a raw config mapping.

    The dotted path is checked against `cls` so that a misspelt override fails with the closest valid key,
    just like a misspelt key in the file.
    """
    for item in overrides:
        item = item.removeprefix("--")
        if "=" not in item:
            raise ConfigError(f"override '{item}': expected section.key=value")
        path, raw = item.split("=", 1)
        keys = path.split(".")
        node, node_cls = data, cls
        for depth, key in enumerate(keys):
            fields = {f.name: f for f in dataclasses.fields(node_cls)}
            if key not in fields:
                prefix = ".".join(keys[:depth]) or "config"
                raise ConfigError(f"override '{path}': unknown key '{key}' in {prefix}{_closest(key, list(fields))}")
            if depth == len(keys) - 1:
                try:
                    node[key] = yaml.safe_load(raw)
                except yaml.YAMLError as exc:
                    raise ConfigError(f"override '{path}': the value {raw!r} is not valid YAML (quote a string, "
                                      f"close brackets): {str(exc).splitlines()[0]}") from exc
            else:
                hint = typing.get_type_hints(node_cls)[key]
                if not dataclasses.is_dataclass(hint):
                    raise ConfigError(f"override '{path}': '{key}' is a value, not a section")
                node = node.setdefault(key, {})
                node_cls = hint
    return data


def _merge(base: dict[str, Any], own: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in own.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def read_yaml(path: str | Path, _seen: tuple[Path, ...] = ()) -> dict[str, Any]:
    """A config file's mapping, with its `base:` chain merged in (the file's own keys win)."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"config file not found: {path}" + (f" (the base of {_seen[-1]})" if _seen else ""))
    if path.resolve() in _seen:
        raise ConfigError(f"{path}: its base: chain comes back to itself ({' -> '.join(map(str, _seen))})")
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML: {exc}") from exc
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level, found {type(data).__name__}")
    base = data.pop("base", None)
    if base is None:
        return data
    if not isinstance(base, str):
        raise ConfigError(f"{path}: base: is the file this config starts from (a path), found {base!r}")
    return _merge(read_yaml(path.parent / base, (*_seen, path.resolve())), data)


def load(cls: type[T], path: str | Path | None, overrides: list[str] = ()) -> T:
    """Read `cls` from a YAML file (or its defaults when `path` is None), then apply overrides."""
    data = read_yaml(path) if path is not None else {}
    data = apply_overrides(data, list(overrides), cls)
    return from_dict(cls, data, str(path) if path is not None else "config")


def parse_bool(text: str) -> bool:
    """An argparse type for a positive option given a value: `--reference=false`."""
    value = yaml.safe_load(text) if isinstance(text, str) else text
    if not isinstance(value, bool):
        raise ValueError(f"expected true or false, found {text!r}")
    return value


def parse_with_settings(parser, argv: list[str] | None):
    """`parser`'s arguments, and the `--section.key=value` settings given beside them (in order). Anything else
    unknown is refused by the parser, with the dialect named."""
    args, rest = parser.parse_known_args(argv)
    bad = [r for r in rest if not (r.startswith("--") and "=" in r)]
    if bad:
        parser.error(f"unrecognised argument {bad[0]!r}: settings are given as --section.key=value")
    return args, rest
