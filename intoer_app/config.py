"""Settings: one declaration per setting, read by validation, `config defaults` and `config check`.

Each pipeline part owns a settings dataclass (``FlowParams``, ``PolicySettings``,
``AudioSettings``...) and each of its fields is declared with ``setting(default, doc,
range...)``: the field's annotation is its type, ``doc`` its one-line description. A TOML
file has one table per part (``intoer_app/config_tables.py`` lists them); flags override
single keys. Everything a user can set -- a TOML value or a flag -- goes through
``check_value`` before any part is built, so a typo, ``"no"`` for ``false``, a ``nan`` or a
fraction where a frame count is wanted is refused with one line naming the file (or flag),
the key and the problem, instead of silently changing what the user hears.
"""

from __future__ import annotations

import dataclasses
import difflib
import json
import math
import numbers
import re
import tomllib
import types
import typing
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any, Literal, TypeVar

from intoer_app.errors import ConfigError

T = TypeVar("T")


@dataclass(frozen=True)
class Setting:
    """What a setting may be, beyond its type: a closed or open range, choices, a pattern."""

    doc: str
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[Any, ...] = ()
    pattern: str | None = None  # full match, for strings (and list items)
    pattern_doc: str = ""  # what the pattern means, for messages
    min_items: int = 0  # lists


def setting(default: Any, doc: str, **limits: Any) -> Any:
    """A dataclass field whose default, description and limits are its declaration."""
    return dataclasses.field(default=default, metadata={"setting": Setting(doc, **limits)})


@dataclass(frozen=True)
class Kind:
    """A setting's type as read from the field annotation."""

    base: type  # bool, int, float or str (object: a type TOML cannot say, not checked)
    words: tuple[str, ...] = ()  # strings allowed besides a number (``float | Literal["auto"]``)
    seq: bool = False  # tuple[base, ...]: a TOML array
    optional: bool = False  # ``X | None``: unset by default, a TOML value must be an X


@dataclass(frozen=True)
class Declared:
    """One setting of one table: the unit every check, message and default line is made of."""

    name: str
    kind: Kind
    default: Any
    spec: Setting


def kind_of(annotation: Any) -> Kind:
    """Kind of a resolved annotation (bool, int, float, str, Literal, X | None, tuple[X, ...])."""
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if origin in (typing.Union, types.UnionType):
        rest = [a for a in args if a is not type(None)]
        optional = len(rest) < len(args)
        words = tuple(w for a in rest if typing.get_origin(a) is Literal for w in typing.get_args(a))
        numbers_ = [a for a in rest if typing.get_origin(a) is not Literal]
        if len(numbers_) == 1:
            inner = kind_of(numbers_[0])
            return dataclasses.replace(inner, words=inner.words + words, optional=optional)
        if not numbers_ and words:
            return Kind(str, optional=optional)
        return Kind(object, optional=optional)
    if origin is Literal:
        return Kind(type(args[0]))
    if origin is tuple and len(args) == 2 and args[1] is Ellipsis:
        return dataclasses.replace(kind_of(args[0]), seq=True)
    if annotation in (bool, int, float, str):
        return Kind(annotation)
    return Kind(object)  # not a TOML type: passed through (tests/test_config_validation.py flags it)


def _literal_choices(annotation: Any) -> tuple[Any, ...]:
    """``Literal["a", "b"]`` (alone or with None) -> ("a", "b"); else ()."""
    if typing.get_origin(annotation) is Literal:
        return typing.get_args(annotation)
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        if all(typing.get_origin(a) is Literal for a in args):
            return tuple(w for a in args for w in typing.get_args(a))
    return ()


# Declarations of dataclasses defined where ``setting`` is not used (``register_extra``).
_EXTRA: dict[type, tuple[tuple[str, Setting], ...]] = {}


@cache
def declared(cls: type, extra: tuple[tuple[str, Setting], ...] = ()) -> tuple[Declared, ...]:
    """Every field of settings dataclass ``cls``, with its ``setting`` metadata (or, for a
    class declared elsewhere, ``extra``). A field with neither is still type-checked."""
    hints = typing.get_type_hints(cls)
    more = dict(extra)
    out = []
    for f in dataclasses.fields(cls):
        spec = f.metadata.get("setting") or more.get(f.name) or Setting("(undocumented)")
        choices = _literal_choices(hints[f.name])
        if choices and not spec.choices:
            spec = dataclasses.replace(spec, choices=choices)
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()  # type: ignore[misc]
        out.append(Declared(f.name, kind_of(hints[f.name]), default, spec))
    return tuple(out)


# ---------------------------------------------------------------- checking one value

def _fmt(x: float) -> str:
    return str(int(x)) if float(x).is_integer() and abs(x) < 1e12 else f"{float(x):g}"


def describe(d: Declared) -> str:
    """What ``d`` may be, in words: "a number in [0, 1]", "true or false", ..."""
    k, s = d.kind, d.spec
    if k.base is bool:
        what = "true or false"
    elif k.base is object:
        what = "any value"
    elif s.choices:
        what = "one of " + ", ".join(toml_value(c) for c in s.choices)
    elif k.base is str:
        what = s.pattern_doc or "a string"
    else:
        what = "a whole number" if k.base is int else "a number"
        lo = None if s.lo is None else f"{'>' if s.lo_open else '>='} {_fmt(s.lo)}"
        hi = None if s.hi is None else f"{'<' if s.hi_open else '<='} {_fmt(s.hi)}"
        if lo and hi:
            what += f" in {'(' if s.lo_open else '['}{_fmt(s.lo)}, {_fmt(s.hi)}{')' if s.hi_open else ']'}"
        elif lo or hi:
            what += f" {lo or hi}"
    if k.words:
        what += " or " + " or ".join(toml_value(w) for w in k.words)
    if k.seq:
        what = (f"a list of at least {s.min_items}" if s.min_items else "a list") + f", each {what}"
    return what


_MISFIT = object()


def _fit(d: Declared, v: Any) -> Any:
    """``v`` normalized to ``d``'s type, or ``_MISFIT`` when it is not one of ``d``'s values."""
    k, s = d.kind, d.spec
    if k.words and isinstance(v, str):
        return v if v in k.words else _MISFIT
    if k.base is object:
        return v
    if k.base is bool:
        ok = isinstance(v, bool)
    elif k.base is int:
        ok = isinstance(v, numbers.Integral) and not isinstance(v, bool)
        v = int(v) if ok else v
    elif k.base is float:
        ok = isinstance(v, numbers.Real) and not isinstance(v, bool) and abs(v) < 1e300 and math.isfinite(v)
        v = float(v) if ok else v
    else:
        ok = isinstance(v, str) and (s.pattern is None or re.fullmatch(s.pattern, v) is not None)
    if not ok or (s.choices and v not in s.choices):
        return _MISFIT
    if k.base in (int, float):
        if s.lo is not None and (v <= s.lo if s.lo_open else v < s.lo):
            return _MISFIT
        if s.hi is not None and (v >= s.hi if s.hi_open else v > s.hi):
            return _MISFIT
    return v


def check_value(d: Declared, v: Any) -> Any:
    """``v`` normalized (ints for int fields, floats for float fields, tuples for lists),
    or ``ValueError("must be ...")``. Python's loose readings are refused: a string is not
    a bool, a bool is not a number, 5.5 is not a frame count, nan and inf are no numbers."""
    if v is None and d.kind.optional:
        return None
    if d.kind.seq:
        ok = isinstance(v, (list, tuple)) and len(v) >= d.spec.min_items
        out: Any = tuple(_fit(d, x) for x in v) if ok else _MISFIT
        if out is _MISFIT or any(x is _MISFIT for x in out):
            raise ValueError(f"must be {describe(d)}")
        return out
    out = _fit(d, v)
    if out is _MISFIT:
        raise ValueError(f"must be {describe(d)}")
    return out


def parse_text(d: Declared, text: str) -> Any:
    """A flag's text as the value it names (numbers parsed; anything else stays text)."""
    if d.kind.seq or d.kind.base is str or text in d.kind.words:
        return text
    if d.kind.base is bool:
        return {"true": True, "false": False}.get(text.strip().lower(), text)
    try:
        return int(text) if d.kind.base is int else float(text)
    except ValueError:
        return text


def check_fields(obj: Any, label: str) -> None:
    """``__post_init__`` of a settings dataclass: every field against its declaration, so a
    part built in code is held to exactly what a file is (and normalized the same way: a
    list stored in a session's JSON becomes the tuple it was)."""
    for d in declared(type(obj), _EXTRA.get(type(obj), ())):
        value = getattr(obj, d.name)
        try:
            object.__setattr__(obj, d.name, check_value(d, value))
        except ValueError as exc:
            raise ConfigError(f"{label} {d.name} = {show(value)}: {exc}") from None


# ---------------------------------------------------------------- TOML text

def toml_value(v: Any) -> str:
    """``v`` as TOML (and as shown in messages)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, numbers.Integral):
        return str(int(v))
    if isinstance(v, numbers.Real):
        v = float(v)
        return ("nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")) if not math.isfinite(v) else repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{...}"
    return repr(v)


show = toml_value


def load_toml(path: Path | None) -> dict[str, dict[str, Any]]:
    """Read a settings file as it is (no checks beyond TOML); ``None`` means defaults only."""
    if path is None:
        return {}
    path = Path(path)
    try:
        # A byte-order mark (Windows editors write one) is not TOML, but harmless.
        data = tomllib.loads(path.read_bytes().decode("utf-8").removeprefix("\ufeff"))
    except FileNotFoundError:
        raise ConfigError(f"{path}: settings file not found") from None
    except IsADirectoryError:
        raise ConfigError(f"{path}: is a folder, not a settings file") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read settings file ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{path}: invalid TOML (not UTF-8 text)") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: invalid TOML ({exc})") from None
    for key, value in data.items():
        if not isinstance(value, dict):
            raise ConfigError(f"{path}: top-level key {key!r} must be a [table]")
    return data


# ---------------------------------------------------------------- tables

@dataclass(frozen=True)
class Table:
    """A TOML table and the settings dataclass it builds."""

    name: str
    cls: type

    def settings(self) -> tuple[Declared, ...]:
        return declared(self.cls, _EXTRA.get(self.cls, ()))

    def get(self, key: str) -> Declared | None:
        return next((d for d in self.settings() if d.name == key), None)


def register_extra(cls: type, extra: dict[str, Setting]) -> None:
    """Declare the settings of a dataclass defined where ``setting`` is not used yet."""
    _EXTRA[cls] = tuple(extra.items())


@dataclass(frozen=True)
class Flag:
    """A command-line flag that sets one key: ``--fps`` is ``[camera] fps``."""

    dest: str  # argparse dest
    table: str
    key: str

    @property
    def option(self) -> str:
        return "--" + self.dest.replace("_", "-")


def load_settings(path: Path | None, tables: dict[str, Table],
                  flags: dict[Flag, Any] | None = None) -> dict[str, dict[str, Any]]:
    """The one way settings are read (``config check``, ``navigate``, ``record``...):
    the file, then flags, every key checked against its declaration and every table's
    part built once (for the checks between keys). Returns the merged, normalized tables;
    ``ConfigError`` names the file or flag, the table, the key and the problem."""
    raw = load_toml(path)
    where = str(path)
    unknown = sorted(set(raw) - set(tables))
    if unknown:
        raise ConfigError(f"{where}: unknown table [{unknown[0]}] "
                          f"({_suggest(unknown[0], list(tables), '[{}]')})")
    merged: dict[str, dict[str, Any]] = {}
    for name, values in raw.items():
        table = tables[name]
        for key, v in values.items():
            d = table.get(key)
            if d is None:
                known = [x.name for x in table.settings()]
                raise ConfigError(_unknown_key(where, name, key, known))
            try:
                merged.setdefault(name, {})[key] = check_value(d, v)
            except ValueError as exc:
                raise ConfigError(f"{where}: [{name}] {key} = {show(v)}: {exc}") from None
    used: dict[str, list[str]] = {}
    for flag, v in (flags or {}).items():
        if v is None:
            continue
        d = tables[flag.table].get(flag.key)
        assert d is not None, flag
        value = parse_text(d, v) if isinstance(v, str) else v
        try:
            merged.setdefault(flag.table, {})[flag.key] = check_value(d, value)
        except ValueError as exc:
            raise ConfigError(f"{flag.option} {v}: [{flag.table}] {flag.key} {exc}") from None
        used.setdefault(flag.table, []).append(f"{flag.option} {v}")
    for name, table in tables.items():
        try:
            table.cls(**merged.get(name, {}))
        except (ConfigError, TypeError, ValueError) as exc:
            origin = ", ".join(([where] if name in raw else []) + used.get(name, [])) or "defaults"
            text = str(exc) if str(exc).startswith(f"[{name}]") else f"[{name}] {exc}"
            raise ConfigError(f"{origin}: {text}") from None
    return merged


# Keys that were renamed: an old config names its key's new name in the error (a near
# miss would point elsewhere: ``min_confidence`` is close to ``path_min_confidence``).
RENAMED: dict[tuple[str, str], str] = {
    # one min_confidence (the matcher's, [match]): the policy's is the bar for moving
    # the spoken position, not for a position existing at all
    ("policy", "min_confidence"): "position_confidence",
}


def _unknown_key(where: str, table: str, key: str, known: list[str]) -> str:
    new = RENAMED.get((table, key))
    if new is not None:
        return f"{where}: [{table}] {key} was renamed {new}"
    return f"{where}: unknown key {key!r} in [{table}] ({_suggest(key, known)})"


def _suggest(word: str, known: list[str], fmt: str = "{}") -> str:
    """'did you mean X?' for a near miss, else the known names."""
    close = difflib.get_close_matches(word, known, n=1, cutoff=0.6)
    if close:
        return f"did you mean {fmt.format(close[0])}?"
    return "known: " + ", ".join(fmt.format(k) for k in known)


def build(cls: type[T], section: str, table: dict[str, dict[str, Any]],
          overrides: dict[str, Any] | None = None, source: str = "settings") -> T:
    """Instantiate dataclass ``cls`` from defaults + ``table[section]`` + non-None overrides,
    each checked against its declaration (``table`` normally comes from ``load_settings``)."""
    import intoer_app.config_tables  # noqa: F401  (declares the tables' settings)

    values = dict(table.get(section, {}))
    values.update({k: v for k, v in (overrides or {}).items() if v is not None})
    decls = {d.name: d for d in declared(cls, _EXTRA.get(cls, ()))}
    unknown = sorted(set(values) - set(decls))
    renamed = [k for k in unknown if (section, k) in RENAMED]
    if renamed:
        raise ConfigError(_unknown_key(source, section, renamed[0], list(decls)))
    if unknown:
        raise ConfigError(f"{source}: unknown key(s) in [{section}]: {', '.join(unknown)} "
                          f"(known: {', '.join(decls)})")
    for key, v in values.items():
        try:
            values[key] = check_value(decls[key], v)
        except ValueError as exc:
            raise ConfigError(f"{source}: [{section}] {key} = {show(v)}: {exc}") from None
    try:
        return cls(**values)
    except (TypeError, ValueError, ConfigError) as exc:
        text = str(exc) if str(exc).startswith(f"[{section}]") else f"[{section}] {exc}"
        raise ConfigError(f"{source}: {text}") from None


def defaults_toml(tables: dict[str, Table]) -> str:
    """Every table's settings with default, one-line description and range, as TOML that
    ``config check`` accepts and that reads back as the defaults."""
    lines = ["# intoer settings: every key with its default. Any key may be left out; "
             "`intoer config check FILE` validates a file."]
    for name, table in tables.items():
        lines += ["", f"[{name}]"]
        for d in table.settings():
            lines.append(f"# {d.spec.doc} ({describe(d)})")
            if d.default is None:
                lines.append(f"# {d.name} = (unset)")
            else:
                lines.append(f"{d.name} = {toml_value(d.default)}")
    return "\n".join(lines) + "\n"
