"""Typed configs from YAML, with `--set a.b=c` overrides.

Every config is a dataclass; YAML is loaded into it strictly: an unknown key, a
missing required key or a value of the wrong type is a `UserError` naming the file
and the dotted key. Overrides are applied to the raw mapping before validation, so
they are checked exactly like the file itself.
"""

from __future__ import annotations

import dataclasses
import math
import re
import types
import typing
from pathlib import Path
from typing import Any, Literal, TypeVar, get_args, get_origin

import yaml

from stack.errors import UserError
from stack.paths import configs_dir

T = TypeVar("T")
_FLOAT = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+")


def load_yaml(path: Path) -> dict[str, Any]:
    """Read a YAML mapping; a missing or malformed file is one clear error."""
    try:
        text = Path(path).read_text()
    except FileNotFoundError:
        raise UserError(f"config file {path} does not exist: check the name or path") from None
    except OSError as e:
        raise UserError(f"cannot read config file {path}: {e.strerror}") from None
    except UnicodeDecodeError:
        raise UserError(f"config file {path} is not UTF-8 text: give a YAML file") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise UserError(f"config file {path} is not valid YAML{at}: fix its syntax") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise UserError(
            f"config file {path} must hold a mapping of keys, not {type(data).__name__}"
        )
    return data


def named_config(kind: str, name: str) -> Path:
    """`configs/<kind>/<name>.yaml`, or a path given directly; unknown names list the choices."""
    p = Path(name)
    if p.suffix in (".yaml", ".yml") and p.exists():
        return p
    path = configs_dir() / kind / f"{name}.yaml"
    if not path.exists():
        choices = ", ".join(available(kind)) or "none"
        raise UserError(
            f"unknown {kind[:-1] if kind.endswith('s') else kind} '{name}': choose one of {choices}"
        )
    return path


def available(kind: str) -> list[str]:
    d = configs_dir() / kind
    return sorted(p.stem for p in d.glob("*.yaml")) if d.is_dir() else []


def parse_override(text: str, prefix: str = "") -> tuple[list[str], Any]:
    """`a.b.c=value` -> (["a", "b", "c"], value parsed as YAML); `prefix` (a run config's
    section, "executor.") is only for messages, which quote the override as given."""
    key, sep, raw = text.partition("=")
    if not sep or not key or any(not part for part in key.split(".")):
        raise UserError(f"--set '{prefix}{text}' is malformed: write --set key.path=value")
    try:
        value = yaml.safe_load(raw) if raw.strip() else ""
    except yaml.YAMLError:
        value = raw
    if isinstance(value, str) and _FLOAT.fullmatch(value.strip()):
        value = float(value)  # YAML 1.1 reads 1e-3 (no dot) as a string
    return key.split("."), value


def apply_overrides(data: dict[str, Any], cls: type, overrides: list[str],
                    prefix: str = "") -> dict[str, Any]:
    """Apply dotted overrides to a raw mapping; a key the dataclass does not have is an error."""
    for text in overrides:
        path, value = parse_override(text, prefix)
        _check_path(cls, path, prefix + text, prefix)
        node = data
        for part in path[:-1]:
            child = node.get(part)
            if not isinstance(child, dict):
                child = {}
                node[part] = child
            node = child
        node[path[-1]] = value
    return data


def _check_path(cls: Any, path: list[str], text: str, prefix: str = "") -> None:
    tp = cls
    for i, part in enumerate(path):
        tp = _strip_optional(tp)
        if tp is Any:
            return  # free-form below here: validated where it is used
        if dataclasses.is_dataclass(tp):
            fields = {f.name: f for f in dataclasses.fields(tp)}
            if part not in fields:
                where = prefix + ".".join(path[:i]) if i else prefix.rstrip(".") or "the config"
                raise UserError(
                    f"--set {text}: unknown key '{part}' in {where}; "
                    f"known keys: {', '.join(fields)}"
                )
            tp = _hints(tp)[part]
        elif get_origin(tp) is dict:
            tp = get_args(tp)[1]
        else:
            raise UserError(f"--set {text}: '{'.'.join(path[:i])}' has no sub-keys")


def from_dict(cls: type[T], data: Any, where: str) -> T:
    """Build dataclass `cls` from a mapping, checking keys and types; `where` names the source."""
    return _convert(cls, data, where, "")


def load(cls: type[T], path: Path, overrides: list[str] = (), prefix: str = "") -> T:
    data = load_yaml(path)
    apply_overrides(data, cls, list(overrides), prefix)
    return from_dict(cls, data, str(path))


def to_dict(obj: Any) -> Any:
    """A dataclass (nested) as plain data, for summaries and recordings."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (list, tuple)):
        return [to_dict(v) for v in obj]
    if isinstance(obj, dict):
        return {k: to_dict(v) for k, v in obj.items()}
    return obj


def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _strip_optional(tp: Any) -> Any:
    if get_origin(tp) in (typing.Union, types.UnionType):
        args = [a for a in get_args(tp) if a is not type(None)]
        if len(args) == 1:
            return args[0]
    return tp


def _describe(tp: Any) -> str:
    return getattr(tp, "__name__", None) or str(tp).replace("typing.", "")


def _convert(tp: Any, value: Any, where: str, key: str) -> Any:
    """`value` as read from YAML, checked and converted to type `tp`; `where` (the file)
    and `key` (its dotted path) name it in the one-line error."""
    at = f"{where}: '{key}'" if key else where
    origin = get_origin(tp)
    if dataclasses.is_dataclass(tp):
        return _dataclass(tp, value, where, key, at)
    if origin in (typing.Union, types.UnionType):
        return _union(tp, value, where, key, at)
    if origin is Literal:
        choices = get_args(tp)
        if value not in choices:
            raise UserError(f"{at} must be one of {', '.join(map(str, choices))}, got {value!r}")
        return value
    if origin in (list, tuple):
        return _sequence(tp, origin, value, where, key, at)
    if origin is dict:
        if not isinstance(value, dict):
            raise UserError(f"{at} must be a mapping, got {type(value).__name__}")
        kt, vt = get_args(tp) or (Any, Any)
        return {
            _convert(kt, k, where, f"{key}.{k}"): _convert(vt, v, where, f"{key}.{k}")
            for k, v in value.items()
        }
    return _scalar(tp, value, at)


def _dataclass(tp: Any, value: Any, where: str, key: str, at: str) -> Any:
    if not isinstance(value, dict):
        raise UserError(f"{at} must be a mapping, got {type(value).__name__}")
    fields = {f.name: f for f in dataclasses.fields(tp)}
    unknown = sorted(map(str, set(value) - set(fields)))  # YAML keys may be numbers
    if unknown:
        raise UserError(f"{at}: unknown key '{unknown[0]}'; known keys: {', '.join(fields)}")
    hints = _hints(tp)
    kwargs = {}
    for name, f in fields.items():
        sub = f"{key}.{name}" if key else name
        if name in value:
            kwargs[name] = _convert(hints[name], value[name], where, sub)
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise UserError(f"{where}: missing required key '{sub}'")
    try:
        return tp(**kwargs)
    except (ValueError, TypeError) as e:
        raise UserError(f"{at}: {e}") from None


def _union(tp: Any, value: Any, where: str, key: str, at: str) -> Any:
    """The first member type the value fits; else the first member's complaint."""
    args = get_args(tp)
    if value is None and type(None) in args:
        return None
    errors = []
    for a in args:
        if a is type(None):
            continue
        try:
            return _convert(a, value, where, key)
        except UserError as e:
            errors.append(str(e))
    raise UserError(errors[0] if errors else f"{at} has the wrong type")


def _sequence(tp: Any, origin: Any, value: Any, where: str, key: str, at: str) -> Any:
    if not isinstance(value, (list, tuple)):
        raise UserError(f"{at} must be a list, got {type(value).__name__}")
    args = get_args(tp)
    if origin is tuple and args and args[-1] is not Ellipsis:
        if len(value) != len(args):
            raise UserError(f"{at} must have {len(args)} items, got {len(value)}")
        pairs = enumerate(zip(args, value, strict=True))
        return tuple(_convert(a, v, where, f"{key}[{i}]") for i, (a, v) in pairs)
    item = args[0] if args else Any
    out = [_convert(item, v, where, f"{key}[{i}]") for i, v in enumerate(value)]
    return tuple(out) if origin is tuple else out


def _scalar(tp: Any, value: Any, at: str) -> Any:
    if tp is Any:
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise UserError(f"{at} must be true or false, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise UserError(f"{at} must be an integer, got {value!r}")
        return value
    if tp is float:
        return _finite(value, at)
    if tp is str:
        if not isinstance(value, str):
            raise UserError(f"{at} must be a string, got {value!r}")
        return value
    if isinstance(tp, type) and isinstance(value, tp):
        return value
    raise UserError(f"{at} must be {_describe(tp)}, got {value!r}")


def _finite(value: Any, at: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise UserError(f"{at} must be a number, got {value!r}")
    try:
        number = float(value)
    except OverflowError:
        number = math.inf
    if not math.isfinite(number):  # no config of ours means "forever" by .inf or .nan
        shown = repr(value) if len(repr(value)) <= 24 else f"{repr(value)[:20]}..."
        raise UserError(f"{at} must be a finite number, got {shown}")
    return number
