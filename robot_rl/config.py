"""Typed configuration layer: nested dataclasses <-> YAML, layered files and CLI overrides.

Configs are plain ``@dataclass`` classes. Each field may carry an *attribute docstring*
(a string literal on the line after the field, as in mjlab)::

    @dataclass
    class SimCfg:
        dt: float = 0.005
        \"\"\"Physics time step [s].\"\"\"

``field_docs(SimCfg)`` reads those strings back (for ``--help`` listings, see ``format_help``).

Supported field types: ``bool``, ``int``, ``float`` (an int is accepted and converted),
``str``, ``pathlib.Path``, ``Optional[X]`` / ``X | None`` and other unions, ``Literal[...]``,
``Enum`` (by value or by name), ``tuple[X, ...]``, ``tuple[X, Y]``, ``list[X]``,
``dict[K, V]`` (``V`` a scalar, container or dataclass), nested dataclasses and ``Any``.

Conversion is strict: no string is parsed into a number, ``bool`` fields accept only
``True``/``False`` (never ``"yes"`` or ``1``), ``int`` fields reject floats; the only implicit
conversion is int -> float. Every error is a ``ConfigError`` naming the dotted path.

Merge semantics, in one place:

* ``from_dict``: at a dataclass level, missing keys keep the field defaults (a nested dataclass
  given partially is laid over that field's default instance); a ``dict`` field's value is
  taken as given (it replaces the default dict), so ``from_dict(cls, to_dict(obj))`` is exact.
* ``merge`` / ``load_config`` yaml layers: mappings are merged recursively, anything else
  (lists included) is replaced. ``load_config`` starts from ``to_dict(cls())`` when ``cls``
  has no required fields, so a layer may patch a single entry of a ``dict`` field.
* ``apply_overrides``: ``a.b.c=value`` sets one leaf; ``key={...}`` merges the mapping in like
  a yaml layer; ``+a.b=value`` may add a key that does not exist yet in a ``dict`` field;
  ``~a.b`` deletes a ``dict`` entry. Dataclass fields are always checked, with suggestions.

YAML is read with PyYAML's safe loader, but with YAML 1.2 core scalars: ``1e-3`` is a float
(PyYAML's 1.1 rules read it as a string), only ``true``/``false`` are booleans (``yes``, ``on``
and ``off`` stay strings), ``007`` is a string, and dates are not converted.
"""

from __future__ import annotations

import ast
import copy
import dataclasses
import difflib
import enum
import functools
import inspect
import numbers
import os
import re
import textwrap
import types
import typing
from collections.abc import Iterable, Mapping
from pathlib import Path, PurePath
from typing import Any, Literal, TypeVar, Union, get_args, get_origin

import yaml

from robot_rl.utils.files import atomic_write_text

__all__ = [
    "ConfigError",
    "apply_overrides",
    "field_docs",
    "format_help",
    "from_dict",
    "load_config",
    "load_yaml",
    "merge",
    "parse_yaml_value",
    "save_yaml",
    "to_dict",
]

T = TypeVar("T")

_NoneType = type(None)
_MISSING = dataclasses.MISSING


class ConfigError(ValueError):
    """Invalid configuration data. ``path`` is the dotted path of the offending entry."""

    def __init__(self, message: str, path: str | None = None):
        super().__init__(message)
        self.path = path


# --------------------------------------------------------------------------------------
# YAML with YAML 1.2 core scalars
# --------------------------------------------------------------------------------------

_BOOL_TAG = "tag:yaml.org,2002:bool"
_INT_TAG = "tag:yaml.org,2002:int"
_FLOAT_TAG = "tag:yaml.org,2002:float"
_TIMESTAMP_TAG = "tag:yaml.org,2002:timestamp"

_BOOL_RE = re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$")
_INT_RE = re.compile(r"^(?:[-+]?(?:0|[1-9][0-9_]*)|[-+]?0x[0-9a-fA-F_]+)$")
_FLOAT_RE = re.compile(
    r"""^(?:[-+]?[0-9][0-9_]*\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?[0-9][0-9_]*[eE][-+]?[0-9]+
        |[-+]?\.[0-9][0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
    re.X,
)
_REPLACED_TAGS = {_BOOL_TAG, _INT_TAG, _FLOAT_TAG, _TIMESTAMP_TAG}


def _core_resolvers(cls) -> None:
    """Swap PyYAML's YAML 1.1 bool/int/float/timestamp resolvers for YAML 1.2 core ones."""
    cls.yaml_implicit_resolvers = {
        first: [(tag, rx) for tag, rx in resolvers if tag not in _REPLACED_TAGS]
        for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
    }
    cls.add_implicit_resolver(_BOOL_TAG, _BOOL_RE, list("tTfF"))
    cls.add_implicit_resolver(_INT_TAG, _INT_RE, list("-+0123456789"))
    cls.add_implicit_resolver(_FLOAT_TAG, _FLOAT_RE, list("-+0123456789."))


class _Loader(yaml.SafeLoader):
    pass


_core_resolvers(_Loader)


class _Dumper(yaml.SafeDumper):
    """Safe dumper that quotes a string if *either* YAML 1.1 or 1.2 would read it as non-str,
    so the files it writes load identically with ``yaml.safe_load`` and with ``load_yaml``."""


_Dumper.yaml_implicit_resolvers = {
    first: list(resolvers) + [r for r in _Loader.yaml_implicit_resolvers.get(first, []) if r not in resolvers]
    for first, resolvers in yaml.SafeDumper.yaml_implicit_resolvers.items()
}
for _first, _resolvers in _Loader.yaml_implicit_resolvers.items():
    _Dumper.yaml_implicit_resolvers.setdefault(_first, list(_resolvers))


def parse_yaml_value(text: str) -> Any:
    """Parse one YAML scalar/flow value (``true``, ``3``, ``1e-3``, ``[1, 2]``, ``{a: 1}``, ``null``)."""
    return yaml.load(text, Loader=_Loader)  # noqa: S506 - _Loader is a SafeLoader subclass


# --------------------------------------------------------------------------------------
# Introspection helpers
# --------------------------------------------------------------------------------------


def _is_dataclass_type(tp: Any) -> bool:
    return isinstance(tp, type) and dataclasses.is_dataclass(tp)


def _is_dataclass_instance(obj: Any) -> bool:
    return dataclasses.is_dataclass(obj) and not isinstance(obj, type)


@functools.cache
def _type_hints(cls: type) -> dict[str, Any]:
    try:
        return typing.get_type_hints(cls)
    except Exception as err:  # unresolvable forward reference, etc.
        raise ConfigError(f"cannot resolve the field annotations of {cls.__qualname__}: {err}") from err


@functools.cache
def _init_fields(cls: type) -> dict[str, dataclasses.Field]:
    return {f.name: f for f in dataclasses.fields(cls) if f.init}


def _field_default(f: dataclasses.Field) -> Any:
    if f.default is not _MISSING:
        return f.default
    if f.default_factory is not _MISSING:
        return f.default_factory()
    return _MISSING


def _strip_optional(tp: Any) -> Any:
    """``X | None`` -> ``X``; other types unchanged."""
    if get_origin(tp) in (Union, types.UnionType):
        args = [a for a in get_args(tp) if a is not _NoneType]
        if len(args) == 1:
            return args[0]
    return tp


def _is_scalar_type(tp: Any) -> bool:
    if get_origin(tp) is Literal:
        return True
    return isinstance(tp, type) and issubclass(tp, (bool, int, float, str, PurePath, enum.Enum))


def _is_dict_type(tp: Any) -> bool:
    return tp is dict or get_origin(tp) is dict


def _dict_args(tp: Any) -> tuple[Any, Any]:
    args = get_args(tp)
    return (args[0], args[1]) if len(args) == 2 else (Any, Any)


def _type_name(tp: Any) -> str:
    if tp is _NoneType or tp is None:
        return "None"
    if tp is Any:
        return "Any"
    if tp is Ellipsis:
        return "..."
    origin = get_origin(tp)
    if origin in (Union, types.UnionType):
        return " | ".join(_type_name(a) for a in get_args(tp))
    if origin is Literal:
        return "Literal[" + ", ".join(repr(a.value if isinstance(a, enum.Enum) else a) for a in get_args(tp)) + "]"
    if origin is not None:
        args = get_args(tp)
        base = getattr(origin, "__name__", repr(origin))
        return f"{base}[{', '.join(_type_name(a) for a in args)}]" if args else base
    if isinstance(tp, type):
        return tp.__name__
    return repr(tp)


def _short_repr(value: Any, limit: int = 80) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _join(path: str, key: Any) -> str:
    return f"{path}.{key}" if path else str(key)


def _where(path: str) -> str:
    return path if path else "<root>"


def _type_error(path: str, tp: Any, value: Any, hint: str = "") -> ConfigError:
    msg = f"{_where(path)}: expected {_type_name(tp)}, got {type(value).__name__} {_short_repr(value)}{hint}"
    return ConfigError(msg, path)


def _unknown_key(path: str, key: Any, valid: Iterable[Any], hint_plus: bool = False) -> ConfigError:
    valid = [str(k) for k in valid]
    full = _join(path, key)
    level = f"'{path}'" if path else "top level"
    msg = f"unknown key '{full}'. Valid keys at {level}: {', '.join(valid) if valid else '(none)'}"
    close = difflib.get_close_matches(str(key), valid, n=1, cutoff=0.6)
    if close:
        msg += f". Did you mean '{_join(path, close[0])}'?"
    if hint_plus:
        msg += " (prefix the override with '+' to add a new key)"
    return ConfigError(msg, full)


# --------------------------------------------------------------------------------------
# Attribute docstrings
# --------------------------------------------------------------------------------------


@functools.cache
def _own_field_docs(cls: type) -> tuple[tuple[str, str], ...]:
    """Attribute docstrings written in ``cls``'s own class body (not its bases)."""
    try:
        source = textwrap.dedent(inspect.getsource(cls))
        tree = ast.parse(source)
    except (OSError, TypeError, SyntaxError):
        return ()
    classdef = next(
        (n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == cls.__name__),
        None,
    )
    if classdef is None:
        return ()
    docs = []
    body = classdef.body
    for node, nxt in zip(body, body[1:]):
        if (
            isinstance(node, (ast.AnnAssign, ast.Assign))
            and isinstance(nxt, ast.Expr)
            and isinstance(nxt.value, ast.Constant)
            and isinstance(nxt.value.value, str)
        ):
            targets = [node.target] if isinstance(node, ast.AnnAssign) else node.targets
            for target in targets:
                if isinstance(target, ast.Name):
                    docs.append((target.id, inspect.cleandoc(nxt.value.value)))
    return tuple(docs)


def field_docs(cls: type) -> dict[str, str]:
    """Map field name -> attribute docstring for a dataclass (inherited docs included).

    Read from the class source with ``inspect.getsource`` + ``ast`` and cached per class.
    Fields without a docstring are absent; a class without available source gives ``{}``.
    """
    if not isinstance(cls, type):
        cls = type(cls)
    merged: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        if klass is object:
            continue
        merged.update(_own_field_docs(klass))
    if dataclasses.is_dataclass(cls):
        order = [f.name for f in dataclasses.fields(cls)]
        return {name: merged[name] for name in order if name in merged}
    return merged


def format_help(cls: type, prefix: str = "") -> str:
    """``--help``-style listing of every (nested) field: dotted name, type, default, docstring.

    Defaults shown are the effective ones (a nested field's ``default_factory`` instance)."""
    lines: list[str] = []
    _format_help(cls, None, prefix, lines, seen=())
    return "\n".join(lines)


def _format_help(cls: type, defaults: Any, prefix: str, lines: list[str], seen: tuple[type, ...]) -> None:
    docs = field_docs(cls)
    hints = _type_hints(cls)
    for name, f in _init_fields(cls).items():
        tp = hints[name]
        default = getattr(defaults, name) if defaults is not None else _field_default(f)
        inner = _strip_optional(tp)
        nested = _is_dataclass_type(inner) and inner not in seen and (default is None or isinstance(default, inner))
        line = f"{prefix}{name}: {_type_name(tp)}"
        if default is _MISSING:
            line += "  (required)"
        elif not nested or default is None:
            try:
                shown = to_dict(default)
            except ConfigError:
                shown = default
            line += f" = {shown!r}"
        lines.append(line)
        if name in docs:
            lines.extend("    " + doc_line for doc_line in docs[name].splitlines())
        if nested:
            sub_cls = type(default) if isinstance(default, inner) else inner
            sub_defaults = default if isinstance(default, inner) else None
            _format_help(sub_cls, sub_defaults, f"{prefix}{name}.", lines, seen + (cls,))


# --------------------------------------------------------------------------------------
# dict -> dataclass
# --------------------------------------------------------------------------------------


def from_dict(cls: type[T], data: Mapping[str, Any], path: str = "") -> T:
    """Build a ``cls`` instance from plain data, strictly.

    Unknown keys, wrong types and missing required fields raise ``ConfigError`` naming the
    dotted path (prefixed by ``path``). Missing optional keys keep the field defaults. The
    constructor is called, so ``__post_init__`` validation runs; a ``ValueError``,
    ``TypeError`` or ``AssertionError`` it raises is re-raised as ``ConfigError``.
    """
    if not _is_dataclass_type(cls):
        raise TypeError(f"from_dict expects a dataclass type, got {cls!r}")
    return _from_dict(cls, data, path, base=None)


def _from_dict(cls: type, data: Any, path: str, base: Any) -> Any:
    if not isinstance(data, Mapping):
        raise ConfigError(
            f"{_where(path)}: expected a mapping for {cls.__name__}, "
            f"got {type(data).__name__} {_short_repr(data)}",
            path,
        )
    fields = _init_fields(cls)
    hints = _type_hints(cls)
    for key in data:
        if key not in fields:
            raise _unknown_key(path, key, fields)
    kwargs: dict[str, Any] = {}
    missing = []
    for name, f in fields.items():
        if name in data:
            sub_base = _MISSING
            if _is_dataclass_type(_strip_optional(hints[name])):
                sub_base = getattr(base, name) if base is not None else _field_default(f)
            kwargs[name] = _convert(hints[name], data[name], _join(path, name), base=sub_base)
        elif base is not None:
            kwargs[name] = copy.deepcopy(getattr(base, name))
        elif f.default is _MISSING and f.default_factory is _MISSING:
            missing.append(name)
    if missing:
        raise ConfigError(
            f"{_where(path)}: missing required key(s) for {cls.__name__}: {', '.join(missing)}",
            path,
        )
    try:
        return cls(**kwargs)
    except ConfigError:
        raise
    except (ValueError, TypeError, AssertionError) as err:
        raise ConfigError(f"{_where(path)}: invalid {cls.__name__}: {err}", path) from err


def _convert(tp: Any, value: Any, path: str, base: Any = _MISSING, exact: bool = False) -> Any:
    """Check/convert ``value`` against annotation ``tp``. ``base``: default instance for a
    nested dataclass given partially. ``exact``: refuse int -> float (used to rank unions)."""
    if tp is Any or tp is object:
        return value
    if tp is _NoneType or tp is None:
        if value is None:
            return None
        raise _type_error(path, tp, value)

    origin = get_origin(tp)
    args = get_args(tp)

    if origin in (Union, types.UnionType):
        if value is None:
            if _NoneType in args:
                return None
            raise _type_error(path, tp, value)
        options = [a for a in args if a is not _NoneType]
        if len(options) == 1:
            try:
                return _convert(options[0], value, path, base=base)
            except ConfigError as err:
                if err.path == path and _is_scalar_type(options[0]):
                    raise _type_error(path, tp, value) from None  # say "expected X | None"
                raise
        for strict in (True, False):
            for option in options:
                try:
                    return _convert(option, value, path, base=base, exact=strict)
                except ConfigError:
                    continue
        raise _type_error(path, tp, value)

    if origin is Literal:
        for allowed in args:
            if isinstance(allowed, enum.Enum):
                if value is allowed or value == allowed.value or value == allowed.name:
                    return allowed
            elif (
                value == allowed
                and isinstance(value, bool) == isinstance(allowed, bool)
                and isinstance(value, str) == isinstance(allowed, str)
            ):
                return allowed
        choices = ", ".join(repr(a.value if isinstance(a, enum.Enum) else a) for a in args)
        raise ConfigError(
            f"{_where(path)}: expected one of {choices}, got {type(value).__name__} {_short_repr(value)}",
            path,
        )

    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        if isinstance(value, tp):
            return value
        for member in tp:
            if member.value == value and isinstance(value, bool) == isinstance(member.value, bool):
                return member
        if isinstance(value, str) and value in tp.__members__:
            return tp[value]
        choices = ", ".join(repr(m.value) for m in tp)
        raise ConfigError(
            f"{_where(path)}: expected {tp.__name__} (one of {choices}), "
            f"got {type(value).__name__} {_short_repr(value)}",
            path,
        )

    if tp is bool:
        if isinstance(value, bool):
            return value
        if type(value).__name__ == "bool_":  # numpy.bool_
            return bool(value)
        raise _type_error(path, tp, value, hint=" (use true or false)")
    if tp is int:
        if isinstance(value, numbers.Integral) and not isinstance(value, bool):
            return int(value)
        raise _type_error(path, tp, value)
    if tp is float:
        if isinstance(value, numbers.Real) and not isinstance(value, bool):
            if exact and isinstance(value, numbers.Integral):
                raise _type_error(path, tp, value)
            return float(value)
        raise _type_error(path, tp, value)
    if tp is str:
        if isinstance(value, str):
            return str(value)
        raise _type_error(path, tp, value)
    if isinstance(tp, type) and issubclass(tp, PurePath):
        if isinstance(value, (str, PurePath)):
            return tp(value)
        raise _type_error(path, tp, value)

    if _is_dataclass_type(tp):
        if isinstance(value, tp):
            return value
        if isinstance(value, Mapping):
            if isinstance(base, tp):
                # Lay the given keys over the field's default instance (keeps a default_factory's values).
                return _from_dict(type(base), value, path, base=base)
            return _from_dict(tp, value, path, base=None)
        raise ConfigError(
            f"{_where(path)}: expected a mapping for {tp.__name__}, got {type(value).__name__} {_short_repr(value)}",
            path,
        )

    if tp is list or origin is list:
        if not isinstance(value, (list, tuple)):
            raise _type_error(path, tp, value)
        item_tp = args[0] if args else Any
        return [_convert(item_tp, v, f"{path}[{i}]") for i, v in enumerate(value)]

    if tp is tuple or origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise _type_error(path, tp, value)
        if not args:
            return tuple(value)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(args[0], v, f"{path}[{i}]") for i, v in enumerate(value))
        if args == ((),):
            args = ()
        if len(value) != len(args):
            raise ConfigError(
                f"{_where(path)}: expected {_type_name(tp)} with exactly {len(args)} item(s), "
                f"got {len(value)}: {_short_repr(value)}",
                path,
            )
        return tuple(_convert(a, v, f"{path}[{i}]") for i, (a, v) in enumerate(zip(args, value)))

    if _is_dict_type(tp):
        if not isinstance(value, Mapping):
            raise _type_error(path, tp, value)
        key_tp, val_tp = _dict_args(tp)
        out = {}
        for k, v in value.items():
            key = _convert(key_tp, k, f"{_join(path, k)} (key)")
            out[key] = _convert(val_tp, v, _join(path, k))
        return out

    raise ConfigError(f"{_where(path)}: unsupported field type {_type_name(tp)}", path)


# --------------------------------------------------------------------------------------
# dataclass -> dict, yaml files
# --------------------------------------------------------------------------------------


def to_dict(obj: Any, path: str = "") -> Any:
    """Plain, yaml-safe data for ``obj``: dataclasses -> dicts (init fields, in declaration
    order), tuples -> lists, enums -> their values, paths -> strings. Raises ``ConfigError``
    naming the path of anything that has no YAML form (a callable, a tensor, ...)."""
    if _is_dataclass_instance(obj):
        return {name: to_dict(getattr(obj, name), _join(path, name)) for name in _init_fields(type(obj))}
    if isinstance(obj, enum.Enum):
        return to_dict(obj.value, path)
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, numbers.Integral):
        return int(obj)
    if isinstance(obj, numbers.Real):
        return float(obj)
    if type(obj).__name__ == "bool_":
        return bool(obj)
    if isinstance(obj, PurePath):
        return str(obj)
    if isinstance(obj, Mapping):
        out = {}
        for k, v in obj.items():
            key = to_dict(k, f"{_join(path, k)} (key)")
            if not isinstance(key, (str, int, float, bool)):
                raise ConfigError(f"{_where(path)}: dict key {_short_repr(k)} has no YAML form", path)
            out[key] = to_dict(v, _join(path, k))
        return out
    if isinstance(obj, (list, tuple)):
        return [to_dict(v, f"{path}[{i}]") for i, v in enumerate(obj)]
    raise ConfigError(
        f"{_where(path)}: cannot serialize {type(obj).__name__} {_short_repr(obj)} to YAML", path
    )


def save_yaml(obj: Any, path: str | os.PathLike) -> Path:
    """Write ``to_dict(obj)`` as YAML, atomically (``robot_rl.utils.files.atomic_write_text``: readers
    never see a partial file; the temp file is removed on failure). Parent folders are created.
    Returns the path."""
    text = yaml.dump(to_dict(obj), Dumper=_Dumper, sort_keys=False, default_flow_style=False, allow_unicode=True)
    return atomic_write_text(path, text)


def load_yaml(path: str | os.PathLike) -> dict[str, Any]:
    """Read a YAML mapping (empty file -> ``{}``). ``ConfigError`` for a missing file, a
    folder, invalid YAML (with line/column) or a top level that is not a mapping."""
    path = Path(path)
    if not path.exists():
        raise ConfigError(f"config file not found: {path} (resolved: {path.resolve()})")
    if not path.is_file():
        raise ConfigError(f"config path is not a file: {path}")
    try:
        with path.open("r", encoding="utf-8") as fh:
            data = yaml.load(fh, Loader=_Loader)  # noqa: S506 - _Loader is a SafeLoader subclass
    except yaml.YAMLError as err:
        raise ConfigError(f"invalid YAML in {path}: {err}") from err
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: top level must be a mapping, got {type(data).__name__}")
    return data


# --------------------------------------------------------------------------------------
# Layering: merge, overrides, load_config
# --------------------------------------------------------------------------------------


def merge(base: Mapping[str, Any], update: Mapping[str, Any]) -> dict[str, Any]:
    """Deep merge: mappings are merged key by key, every other value in ``update`` (lists
    included) replaces the one in ``base``. Returns a new dict; the inputs are not modified."""
    if not isinstance(base, Mapping) or not isinstance(update, Mapping):
        raise ConfigError(
            f"merge expects two mappings, got {type(base).__name__} and {type(update).__name__}"
        )
    out = {k: copy.deepcopy(v) for k, v in base.items()}
    for key, value in update.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


_KEY_RE = re.compile(r"^[^\s=.]+(?:\.[^\s=.]+)*$")
_FORM = "expected the form key.subkey=value (e.g. sim.dt=0.005), +key=value to add a new key, or ~key to delete one"


def _parse_override(text: Any) -> tuple[str, list[str], Any, str | None]:
    """-> (op, keys, value, raw) with op in {'set', 'add', 'delete'}."""
    if not isinstance(text, str):
        raise ConfigError(f"override must be a string, got {type(text).__name__} {_short_repr(text)}")
    body = text.strip()
    op = "set"
    if body.startswith("~"):
        op, body = "delete", body[1:]
    elif body.startswith("+"):
        op, body = "add", body[1:]
    if op == "delete":
        key, _, raw = body.partition("=")
        if raw.strip():
            raise ConfigError(f"malformed override {text!r}: ~key deletes a key and takes no value")
    else:
        if "=" not in body:
            raise ConfigError(f"malformed override {text!r}: {_FORM}")
        key, _, raw = body.partition("=")
    key = key.strip()
    if not _KEY_RE.match(key):
        raise ConfigError(f"malformed override {text!r}: bad key {key!r}; {_FORM}")
    if op == "delete":
        return op, key.split("."), None, None
    raw = raw.strip()
    try:
        value = parse_yaml_value(raw)
    except yaml.YAMLError as err:
        raise ConfigError(f"override {text!r}: cannot parse value {raw!r} as YAML: {err}") from err
    return op, key.split("."), value, raw


def _coerce_key(key: Any, key_tp: Any) -> Any:
    """CLI dict keys are strings; convert for ``dict[int, X]`` and friends."""
    if isinstance(key, str) and _strip_optional(key_tp) in (int, float):
        try:
            return parse_yaml_value(key)
        except yaml.YAMLError:
            return key
    return key


def _set(
    root: dict,
    keys: list[str],
    value: Any,
    raw: str | None,
    schema: Any,
    *,
    allow_new: bool,
    delete: bool,
    prefix: str,
) -> None:
    node, tp, path = root, schema, prefix
    for i, key in enumerate(keys):
        last = i == len(keys) - 1
        inner = None if tp is None else _strip_optional(tp)
        if inner is None or inner is Any:
            child_tp = None
            if key not in node and (not allow_new or delete):
                raise _unknown_key(path, key, node.keys(), hint_plus=not delete)
        elif _is_dataclass_type(inner):
            fields = _init_fields(inner)
            if key not in fields:
                raise _unknown_key(path, key, fields)
            if delete and last:
                raise ConfigError(
                    f"cannot delete '{_join(path, key)}': it is a field of {inner.__name__} "
                    f"(set it instead, e.g. {_join(path, key)}=null for an optional field)",
                    _join(path, key),
                )
            child_tp = _type_hints(inner)[key]
        elif _is_dict_type(inner):
            key_tp, child_tp = _dict_args(inner)
            key = _coerce_key(key, key_tp)
            if key not in node and (not allow_new or delete):
                raise _unknown_key(path, key, node.keys(), hint_plus=not delete)
        else:
            raise ConfigError(
                f"cannot set '{_join(path, '.'.join(map(str, keys[i:])))}': "
                f"'{_where(path)}' is {_type_name(tp)}, not a mapping",
                path,
            )
        child_path = _join(path, key)

        if last:
            if delete:
                del node[key]
            else:
                _assign(node, key, value, raw, child_tp, child_path, allow_new=allow_new)
            return

        child = node.get(key)
        child_inner = None if child_tp is None else _strip_optional(child_tp)
        if child_inner is not None and child_inner is not Any and not (
            _is_dataclass_type(child_inner) or _is_dict_type(child_inner)
        ):
            raise ConfigError(
                f"cannot set '{_join(path, '.'.join(map(str, keys[i:])))}': "
                f"'{child_path}' is {_type_name(child_tp)}, not a mapping",
                child_path,
            )
        if child is None:
            child = node[key] = {}
        elif not isinstance(child, dict):
            raise ConfigError(
                f"cannot set '{_join(path, '.'.join(map(str, keys[i:])))}': '{child_path}' holds "
                f"{type(child).__name__} {_short_repr(child)}, not a mapping",
                child_path,
            )
        node, tp, path = child, child_tp, child_path


def _assign(node: dict, key: Any, value: Any, raw: str | None, tp: Any, path: str, *, allow_new: bool) -> None:
    inner = None if tp is None else _strip_optional(tp)
    if isinstance(value, Mapping) and value:
        target_is_mapping = (
            isinstance(node.get(key), dict)
            if inner is None or inner is Any
            else (_is_dataclass_type(inner) or _is_dict_type(inner))
        )
        if target_is_mapping:
            # Merge the mapping in like a yaml layer: dataclass keys are checked, dict keys may be new.
            if not isinstance(node.get(key), dict):
                node[key] = {}
            for sub_key, sub_value in value.items():
                _set(
                    node[key],
                    [sub_key],
                    sub_value,
                    None,
                    tp,
                    allow_new=True,
                    delete=False,
                    prefix=path,
                )
            return
    if tp is not None:
        try:
            _convert(tp, value, path)
        except ConfigError as err:
            # `name=007` or `tag=1` for a str field: keep the text as written.
            fallback = raw is not None and (raw == "" or isinstance(value, (bool, int, float)))
            if not fallback:
                raise
            try:
                _convert(tp, raw, path)
            except ConfigError:
                raise err from None
            value = raw
    node[key] = copy.deepcopy(value)


def apply_overrides(data_or_obj: Any, overrides: Iterable[str], cls: type | None = None) -> Any:
    """Apply CLI overrides; returns a new object of the kind given (inputs are not modified).

    Each override is ``a.b.c=value`` with ``value`` parsed as YAML (``true``, ``3``, ``1e-3``,
    ``[1, 2]``, ``null``, ``{kp: 1.0}``). Dotted keys walk nested dataclasses and ``dict``
    fields. A mapping value is merged in. ``+a.b=value`` may create a key missing from a dict,
    ``~a.b`` deletes one. When the schema is known (a dataclass instance, or ``cls`` given with
    a dict) keys and values are checked at once, and a number given for a ``str`` field is kept
    as the text written (``run_name=007`` -> ``"007"``).

    A dataclass instance comes back as a new validated instance (via ``to_dict``/``from_dict``,
    so ``__post_init__`` runs); a dict comes back as a dict.
    """
    if isinstance(overrides, (str, bytes)):
        raise ConfigError(f"overrides must be a list of strings, got a single string {overrides!r}")
    if _is_dataclass_instance(data_or_obj):
        schema = type(data_or_obj)
        data = to_dict(data_or_obj)
    elif isinstance(data_or_obj, Mapping):
        schema = cls
        data = copy.deepcopy(dict(data_or_obj))
    else:
        raise TypeError(f"apply_overrides expects a dataclass instance or a dict, got {type(data_or_obj).__name__}")
    if schema is not None and not _is_dataclass_type(schema):
        raise TypeError(f"cls must be a dataclass type, got {schema!r}")

    for text in overrides:
        op, keys, value, raw = _parse_override(text)
        try:
            _set(data, keys, value, raw, schema, allow_new=op == "add", delete=op == "delete", prefix="")
        except ConfigError as err:
            raise ConfigError(f"override {text!r}: {err}", err.path) from err

    if _is_dataclass_instance(data_or_obj):
        return from_dict(schema, data)
    return data


def _check_keys(tp: Any, data: Any, path: str) -> None:
    """Check only the keys of a (partial) layer against the schema, to report the file early."""
    inner = _strip_optional(tp)
    if not isinstance(data, Mapping):
        return
    if _is_dataclass_type(inner):
        fields = _init_fields(inner)
        hints = _type_hints(inner)
        for key, value in data.items():
            if key not in fields:
                raise _unknown_key(path, key, fields)
            _check_keys(hints[key], value, _join(path, key))
    elif _is_dict_type(inner):
        _, val_tp = _dict_args(inner)
        for key, value in data.items():
            _check_keys(val_tp, value, _join(path, key))


def _has_required_fields(cls: type) -> bool:
    return any(f.default is _MISSING and f.default_factory is _MISSING for f in _init_fields(cls).values())


def load_config(
    cls: type[T],
    yaml_paths: Iterable[str | os.PathLike] | str | os.PathLike | None = (),
    overrides: Iterable[str] | None = (),
    *,
    defaults: bool = True,
) -> T:
    """Layer ``to_dict(cls())`` (when ``defaults`` and ``cls`` has no required fields), each
    yaml file in order (``merge``), then the CLI overrides; validate with ``from_dict``.

    To reload a *complete* config saved by ``save_yaml`` exactly (including ``dict`` entries
    deleted relative to the defaults), use ``from_dict(cls, load_yaml(path))`` or
    ``defaults=False``.
    """
    if not _is_dataclass_type(cls):
        raise TypeError(f"load_config expects a dataclass type, got {cls!r}")
    if yaml_paths is None:
        yaml_paths = []
    elif isinstance(yaml_paths, (str, os.PathLike)):
        yaml_paths = [yaml_paths]
    data: dict[str, Any] = {}
    if defaults and not _has_required_fields(cls):
        data = to_dict(from_dict(cls, {}))
    for yaml_path in yaml_paths:
        layer = load_yaml(yaml_path)
        try:
            _check_keys(cls, layer, "")
        except ConfigError as err:
            raise ConfigError(f"{yaml_path}: {err}", err.path) from err
        data = merge(data, layer)
    data = apply_overrides(data, list(overrides or []), cls=cls)
    return from_dict(cls, data)
