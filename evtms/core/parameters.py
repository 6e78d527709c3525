"""Parameter sets as validated, frozen data: the one validation mechanism of evtms.

Every physical component, the :class:`~evtms.Scenario` and the GA settings
keep their values in a frozen dataclass that derives from
:class:`ParameterSet`.  Each field is declared with :func:`param`, which
stores the unit, the allowed range (bounds) or choices, and the source of the
default value next to the value itself, and, for fields that the command line
sets, the flag, its metavariable and its help text.  Validation at
construction, the command line (flags, help, defaults, error messages), the
genetic algorithm's search box and ``data/thermal_parameters.md``
(:mod:`evtms.app.paramdoc`) all read these declarations.
"""
from __future__ import annotations

import dataclasses
import functools
import math
import numbers
import os
import re
from typing import Any, Mapping, Sequence

__all__ = ["ParameterError", "ParameterSet", "param", "check_range", "check_value", "format_number",
           "inclusive_grid", "cached_constants", "command_line_names", "command_line_message"]


class ParameterError(ValueError):
    """A parameter is unknown or outside its allowed range.

    The message is always a single line that names the parameter and the
    allowed range.  It names a declared field as the Python API spells it,
    ``Scenario.temp_whr_off_celsius`` (:meth:`ParameterSet.label`), and a
    setting as ``Scenario.whr='S1'`` (:meth:`ParameterSet.setting`); the
    command line prints the same message with each of these replaced by the
    field's flag, ``--t-off`` and ``--whr S1`` (:func:`command_line_message`).
    """


def param(
    default: Any,
    *,
    unit: str,
    source: str,
    bounds: tuple[float, float] | None = None,
    choices: Sequence[str] | None = None,
    integer: bool = False,
    optional: bool = False,
    flag: str | None = None,
    metavar: str | None = None,
    help: str | None = None,
    plausible: tuple[float, float] | None = None,
    text: bool = False,
):
    """Declare a parameter field.

    Parameters
    ----------
    default : Any
        Default value (SI units unless ``unit`` says otherwise); ``None`` for
        an optional field.
    unit : str
        Unit of the value, e.g. ``"W/(m2 K)"`` (``"-"`` or ``""`` for none).
    source : str
        Where the default comes from (paper equation, reference, estimate).
    bounds : tuple of float, optional
        Inclusive lower and upper bound that a numeric value must respect.
    choices : sequence of str, optional
        Allowed values of a text field.
    integer : bool
        The value must be a whole number (also implied by a field annotated ``int``).
    optional : bool
        ``None`` is allowed (it means "derived from other fields").
    flag : str, optional
        Command-line flag that sets the field, e.g. ``"--t-amb"``.
    metavar : str, optional
        Short placeholder of the value in ``--help``, e.g. ``"C"``.
    help : str, optional
        One-line help text of the flag (bounds, unit and default are appended).
    plausible : tuple of float, optional
        Range ``(low, high)`` in which the true value plausibly lies, for an
        estimated parameter whose value is uncertain (the reason belongs in
        ``source``); it must contain the default and lie inside ``bounds``.
        :mod:`evtms.studies.uncertainty` samples these ranges; parameters without one
        are held fixed there (paper values, measurements, handbook data).
    text : bool
        The value is a text (implied by a text default; needed for an optional text field).
    """
    if choices is not None:
        kind = "choice"
    elif text or isinstance(default, str):
        kind = "text"
    elif integer:
        kind = "integer"
    else:
        kind = "number"
    if plausible is not None:
        plausible = (float(plausible[0]), float(plausible[1]))
        if kind != "number" or not isinstance(default, numbers.Real):
            raise ParameterError(f"plausible range {plausible} given for a non-numeric parameter")
        if not plausible[0] < plausible[1] or not plausible[0] <= default <= plausible[1]:
            raise ParameterError(f"plausible range {plausible} must be increasing and contain the default {default}")
        if bounds is not None and (plausible[0] < bounds[0] or plausible[1] > bounds[1]):
            raise ParameterError(f"plausible range {plausible} lies outside the allowed range {bounds}")
    metadata = {"unit": unit, "source": source, "bounds": bounds, "kind": kind, "optional": optional,
                "choices": tuple(choices) if choices is not None else None, "flag": flag, "metavar": metavar,
                "help": help, "plausible": plausible}
    return dataclasses.field(default=default, metadata=metadata)


def format_number(x: Any) -> str:
    """Short text of a number: whole numbers in full up to 16 digits, others with 6 significant digits."""
    if isinstance(x, bool) or not isinstance(x, numbers.Real):
        return repr(x)
    if isinstance(x, numbers.Integral):
        if abs(x) < 10**16:
            return str(int(x))
        digits = str(abs(int(x)))
        mantissa = (digits[0] + "." + digits[1:6]).rstrip("0").rstrip(".")
        return f"{'-' if x < 0 else ''}{mantissa}e+{len(digits) - 1}"
    x = float(x)
    if math.isfinite(x) and x == int(x) and abs(x) < 1e16:
        return str(int(x))
    return f"{x:.6g}"


def _range_text(low: float, high: float, unit: str = "") -> str:
    u = f" {unit}" if unit and unit != "-" else ""
    return f"[{format_number(low)}, {format_number(high)}]{u}"


def _named(name: str | None, text: str, sep: str = " ") -> str:
    return text if not name else f"{name}{sep}{text}"


def check_range(name: str | None, value: Any, low: float, high: float, unit: str = "",
                integer: bool = False) -> float | int:
    """Return the number ``value`` (``int`` if ``integer``) or raise :class:`ParameterError`.

    Parameters
    ----------
    name : str or None
        Name used in the message; ``None`` leaves it out (argparse adds the flag).
    value : Any
        A real number (``bool`` and text are rejected).
    low, high : float
        Inclusive bounds.
    unit : str
        Unit shown after the range.
    integer : bool
        Require a whole number.
    """
    what = "a whole number" if integer else "a number"
    if isinstance(value, bool) or not isinstance(value, (int, float, numbers.Real)):
        rng = _range_text(low, high, unit)
        raise ParameterError(_named(name, f"expected {what} in {rng}, got {_show(value)}", ": "))
    try:
        x = float(value)
    except OverflowError:
        x = math.inf if value > 0 else -math.inf
    if not math.isfinite(x) or x < low or x > high:
        rng = _range_text(low, high, unit)
        raise ParameterError(_named(name, f"= {format_number(value)} is outside the allowed range {rng}")
                             if name else f"{format_number(value)} is outside the allowed range {rng}")
    if integer:
        if x != int(x):
            rng = _range_text(low, high, unit)
            raise ParameterError(_named(name, f"expected {what} in {rng}, got {format_number(value)}", ": "))
        return int(x)
    return x


def _show(value: Any) -> str:
    if isinstance(value, numbers.Real) and not isinstance(value, bool):
        return format_number(value)
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def field_kind(f: dataclasses.Field) -> str:
    """Kind of a declared field: ``number``, ``integer`` (also for fields annotated ``int``), ``choice`` or ``text``."""
    kind = f.metadata.get("kind", "number")
    if kind == "number" and f.type in (int, "int", "int | None"):
        return "integer"
    return kind


def check_value(name: str | None, f: dataclasses.Field, value: Any) -> Any:
    """Validate ``value`` against the declaration of field ``f`` and return it normalised.

    Numbers come back as ``float`` (``int`` for whole-number fields); ``None``
    is accepted only for optional fields.  Raises :class:`ParameterError`
    with one line naming ``name`` (left out if ``None``) and what is allowed.
    """
    meta = f.metadata
    kind = field_kind(f)
    if value is None:
        if meta.get("optional"):
            return None
        raise ParameterError(_named(name, f"expected {describe_allowed(f)}, got None", ": "))
    if kind == "choice":
        if not isinstance(value, str) or value not in meta["choices"]:
            raise ParameterError(_named(name, f"unknown value {_show(value)}; allowed: {', '.join(meta['choices'])}",
                                        ": "))
        return value
    if kind == "text":
        if not isinstance(value, str) or not value.strip():
            raise ParameterError(_named(name, f"expected {describe_allowed(f)}, got {_show(value)}", ": "))
        return value
    b = meta.get("bounds") or (-math.inf, math.inf)
    return check_range(name, value, b[0], b[1], meta.get("unit", ""), integer=kind == "integer")


def describe_allowed(f: dataclasses.Field) -> str:
    """What field ``f`` accepts, in words: ``"a number in [0, 1]"``, ``"one of off, summer, winter"``."""
    meta = f.metadata
    kind = field_kind(f)
    if kind == "choice":
        return f"one of {', '.join(meta['choices'])}"
    if kind == "text":
        return "a non-empty text"
    what = "a whole number" if kind == "integer" else "a number"
    b = meta.get("bounds")
    return f"{what} in {_range_text(b[0], b[1], meta.get('unit', ''))}" if b else f"finite {what}"


def parse_text(f: dataclasses.Field, text: str) -> Any:
    """Convert command-line text to the value of field ``f`` and validate it (message without the flag)."""
    kind = field_kind(f)
    if kind in ("choice", "text"):
        return check_value(None, f, text)
    try:
        x = float(text)
    except ValueError:
        raise ParameterError(f"expected {describe_allowed(f)}, got {_show(text)}") from None
    if kind == "integer" and math.isfinite(x) and x == int(x):
        x = int(x)
    return check_value(None, f, x)


@dataclasses.dataclass(frozen=True)
class ParameterSet:
    """Base class for frozen, validated parameter sets.

    At construction every field declared with :func:`param` is type- and
    range-checked (:func:`check_value`) and stored normalised (``float`` or
    ``int``); subclasses add cross-field checks after ``super().__post_init__()``.
    """

    def __new__(cls, *args: Any, **kwargs: Any):
        if kwargs:
            names = {f.name for f in dataclasses.fields(cls)}
            unknown = sorted(set(kwargs) - names)
            if unknown:
                raise ParameterError(f"{cls.__name__}: unknown parameter(s) {', '.join(unknown)}; "
                                     f"known: {', '.join(sorted(names))}")
        return super().__new__(cls)

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            if "unit" not in f.metadata:
                continue
            if field_kind(f) == "text" and isinstance(getattr(self, f.name), os.PathLike):
                object.__setattr__(self, f.name, os.fspath(getattr(self, f.name)))  # a path for a text field
            value = getattr(self, f.name)
            try:
                checked = check_value(None, f, value)
            except ParameterError:  # again with the name in the message (built only on failure)
                checked = check_value(self.label(f.name), f, value)
            if checked is not value:
                object.__setattr__(self, f.name, checked)

    @classmethod
    def label(cls, name: str) -> str:
        """How errors name field ``name``: ``ClassName.name`` (the command line shows its flag instead)."""
        cls.field(name)  # an unknown name is a programming error: fail here, not in a message
        return f"{cls.__name__}.{name}"

    @classmethod
    def setting(cls, name: str, value: Any) -> str:
        """How errors name field ``name`` set to ``value``: ``Scenario.whr='S1'`` (the command line: ``--whr S1``)."""
        return f"{cls.label(name)}={_show(value)}"

    @classmethod
    def field(cls, name: str) -> dataclasses.Field:
        """The declaration of field ``name``."""
        for f in dataclasses.fields(cls):
            if f.name == name:
                return f
        raise ParameterError(f"{cls.__name__}: unknown parameter {name!r}")

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any] | None = None):
        """Build the set from a mapping; unknown keys are rejected."""
        mapping = dict(mapping or {})
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(mapping) - names)
        if unknown:
            raise ParameterError(
                f"{cls.__name__}: unknown parameter(s) {', '.join(unknown)}; known: {', '.join(sorted(names))}"
            )
        return cls(**mapping)

    def values(self) -> dict[str, Any]:
        """Field name → value, for every field of the set."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    def replace(self, **changes: Any):
        """Return a copy with some values changed (validated, unknown keys rejected)."""
        return type(self).from_mapping({**self.values(), **changes})

    @classmethod
    def bounds(cls, name: str) -> tuple[float, float] | None:
        """Allowed range of parameter ``name`` (or ``None`` if unbounded)."""
        return cls.field(name).metadata.get("bounds")

    @classmethod
    def plausible(cls, name: str) -> tuple[float, float] | None:
        """Plausible range of the estimated parameter ``name`` (``None``: held fixed under uncertainty)."""
        return cls.field(name).metadata.get("plausible")

    @classmethod
    def flags(cls) -> dict[str, str]:
        """Field name → command-line flag, for the fields the command line sets."""
        return {f.name: f.metadata["flag"] for f in dataclasses.fields(cls) if f.metadata.get("flag")}

    @classmethod
    def describe(cls) -> list[dict[str, Any]]:
        """One row per parameter: name, default, unit, bounds, plausible range, choices, flag and source."""
        rows = []
        for f in dataclasses.fields(cls):
            rows.append(
                {
                    "name": f.name,
                    "default": f.default,
                    "unit": f.metadata.get("unit", ""),
                    "bounds": f.metadata.get("bounds"),
                    "plausible": f.metadata.get("plausible"),
                    "choices": f.metadata.get("choices"),
                    "flag": f.metadata.get("flag"),
                    "source": f.metadata.get("source", ""),
                }
            )
        return rows


def command_line_names() -> dict[str, str]:
    """``"ClassName.field"`` → command-line flag, for every field with a flag of every loaded :class:`ParameterSet`."""
    names: dict[str, str] = {}
    todo = list(ParameterSet.__subclasses__())
    while todo:
        cls = todo.pop()
        todo.extend(cls.__subclasses__())
        names.update({f"{cls.__name__}.{name}": flag for name, flag in cls.flags().items()})
    return names


def command_line_message(message: str, names: Mapping[str, str] | None = None) -> str:
    """``message`` as the command line says it: each field name replaced by its flag.

    ``Scenario.whr='S1'`` becomes ``--whr S1`` and ``Scenario.temp_whr_off_celsius`` becomes ``--t-off``
    (``names``: ``"ClassName.field"`` → flag, by default :func:`command_line_names`); fields without
    a flag keep their name.
    """
    names = command_line_names() if names is None else names
    if not names:
        return message
    alternatives = "|".join(re.escape(n) for n in sorted(names, key=len, reverse=True))
    pattern = re.compile(rf"(?<![\w.])({alternatives})(?![\w])(?:=('[^']*'|\"[^\"]*\"|[^\s,;:)]+))?")

    def flag(m: re.Match) -> str:
        value = m.group(2)
        if value is None:
            return names[m.group(1)]
        if value[:1] in "'\"":
            value = value[1:-1]
        return f"{names[m.group(1)]} {value}"

    return pattern.sub(flag, message)


def inclusive_grid(low: float, high: float, step: float) -> tuple[float, ...]:
    """``low, low + step, …, high`` (both ends included; values rounded to 1e-10 so 0.1 steps print cleanly)."""
    n = int(round((high - low) / step))
    return tuple(float(round(low + i * step, 10)) for i in range(n + 1))


@functools.lru_cache(maxsize=128)
def cached_constants(owner: Any, *args: Any) -> Any:
    """``owner.constants(*args)``, computed once per equal owner and arguments.

    ``owner`` is a frozen (hashable) parameter set or configuration whose
    ``constants`` method derives the plain records the compiled model reads;
    these do not change for equal values, so repeated runs and steps with
    the same parameters share one record.
    """
    return owner.constants(*args)
