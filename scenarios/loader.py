"""The scenario file format: TOML read, validated and written back.

A scenario file has four parts, all keys carrying their unit in the name::

    [scenario]                 # name, description, topology, detonation_multiple, cost_per_m
    [limits]                   # every field of KinematicLimits
    [[uav]]                    # id, position_m = [x, y, z], speed_mps, yaw_rad, pitch_rad
    [[target]]                 # id, position_m, kind, value, required

Only ``id`` and ``position_m`` (every UAV and target) and ``kind``, ``value``,
``required`` (every target) must be given; any other missing key takes the default
of :mod:`scenarios.model`, which is the single place defaults live. ``name`` defaults
to the file's stem. :func:`dump_scenario` always writes every key, so a dumped file
documents every parameter of the run it came from, and ``load(dump(s)) == s``.

Validation
----------
The reader rejects a bad file with one :class:`ScenarioError` whose message names the
offending field as a path, e.g. ``uav[3].speed_mps: must be a positive number, got -1``.
``uav[k]`` / ``target[k]`` count the ``[[uav]]`` / ``[[target]]`` tables of the file
from 1, so in the usual file (ids 1, 2, 3 ... in order) ``uav[3]`` is UAV 3; the
components of a position are named by axis (``uav[3].position_m[y]``). Checked:

- unknown keys at every level (a misspelt key must not silently become a default);
- types: booleans are not numbers, integers are accepted where a float is expected;
- NaN and infinities anywhere;
- ids: integers >= 1, unique among UAVs and among targets; items are sorted by id,
  because the model's array code uses "index order == number order" for ties;
- speeds > 0 and inside ``[v_min_mps, v_max_mps]`` (the kinematics cannot represent a
  UAV flying outside its own speed envelope);
- pitch 0 (the arc-tangent plan starts level, as Table 2), dive limit inside (0, pi/2];
- accelerations: ``accel_min_mps2 < 0 < accel_max_mps2`` and Eq. 9's
  ``|accel_min_mps2| < accel_max_mps2``; ``v_min_mps < v_max_mps``;
- targets: ``0 < value <= 1e9``, ``1 <= required <= 5000``, a non-empty ``kind``;
- bounds (``scenarios.model``, each with its reason): at most 5000 UAVs and 1000
  targets, coordinates within +-1e6 m, ``cost_per_m <= 1e6``;
- ``detonation_multiple >= 1`` (b < 1 would let a UAV "detonate" by slowing down),
  ``cost_per_m >= 0``;
- at least one UAV and one target;
- the file itself (:func:`read_input_file`, :func:`check_toml_depth`): a regular file (a
  FIFO, a device or a directory is refused without blocking), at most
  :data:`MAX_FILE_BYTES`, arrays and inline tables nested at most :data:`MAX_TOML_DEPTH`.

What is legal but hopeless is a warning, not an error (:func:`scenario_warnings`): a
target that needs more UAVs than the scenario has, a UAV whose detonation speed
``b * v_0`` exceeds ``v_max_mps``. Such scenarios are worth running (they test that a
protocol releases an unfillable target), so the CLI prints the warning and goes on.
"""

from __future__ import annotations

import dataclasses
import math
import os
import stat
import tomllib
from collections.abc import Callable
from numbers import Integral
from pathlib import Path
from typing import Any, TypeVar

from scenarios.model import (
    MAX_COORDINATE_M,
    MAX_COST_PER_M,
    MAX_TARGETS,
    MAX_UAVS,
    MAX_VALUE,
    KinematicLimits,
    Scenario,
    Target,
    UAVState,
    Vec3,
)


class ScenarioError(ValueError):
    """A scenario name, file or parameter is invalid; the message names the field.

    The CLI prints it as one line (``netsim: error: ...``) and exits with status 2.
    """


MAX_FILE_BYTES = 8 * 2**20
"""Largest input file read (scenario or run file): over ten times the largest scenario
the bounds allow (5000 UAVs and 1000 targets dump to about 0.7 MB), so a valid file always
fits, and a huge or endless one (``/dev/zero``) costs one line, not the machine's memory."""
MAX_TOML_DEPTH = 16
"""Deepest nesting of arrays and inline tables in an input file. Ours need 2 (``kills =
[[8, 0.5]]``); tomllib recurses once per level and would raise RecursionError near 1000."""


def read_input_file(path: str | os.PathLike[str]) -> str:
    """The UTF-8 text of an input file, read only if it is a regular file of at most
    :data:`MAX_FILE_BYTES`.

    The file is opened without blocking, so a FIFO is refused instead of waiting for a
    writer, and is read up to the bound alone.

    Raises
    ------
    FileNotFoundError : no such file.
    ScenarioError : not a regular file (a directory, a FIFO, a device), larger than the
        bound, unreadable or not UTF-8; the message does not name the path (callers do).
    """
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except FileNotFoundError:
        raise  # the callers' own message ("no such ... file")
    except OSError as err:
        raise ScenarioError(f"cannot read it ({err.strerror})") from None
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            what = "a directory" if stat.S_ISDIR(mode) else "a special file"
            raise ScenarioError(f"is {what}, not a regular file")
        with os.fdopen(fd, "rb", closefd=False) as handle:
            data = handle.read(MAX_FILE_BYTES + 1)
    except OSError as err:
        raise ScenarioError(f"cannot read it ({err.strerror})") from None
    finally:
        os.close(fd)
    if len(data) > MAX_FILE_BYTES:
        raise ScenarioError(f"is larger than {MAX_FILE_BYTES // 2**20} MiB")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ScenarioError(f"is not UTF-8 text ({err})") from None


def check_toml_depth(text: str) -> None:
    """Refuse TOML text whose arrays and inline tables nest deeper than
    :data:`MAX_TOML_DEPTH`, before tomllib recurses into them.

    Brackets and braces are counted outside strings and comments; a table header such as
    ``[[uav]]`` opens and closes on its line, so it never adds up.

    Raises
    ------
    ScenarioError : the text nests too deeply (the message gives the line).
    """
    depth, line, i, n = 0, 1, 0, len(text)
    while i < n:
        c = text[i]
        if c in "[{":
            depth += 1
            if depth > MAX_TOML_DEPTH:
                raise ScenarioError(
                    f"line {line}: arrays or tables nested deeper than {MAX_TOML_DEPTH} levels"
                )
        elif c in "]}":
            depth = max(0, depth - 1)
        elif c == "\n":
            line += 1
        elif c == "#":
            i = _line_end(text, i)
            continue
        elif c in "\"'":
            quote = text[i : i + 3] if text.startswith(c * 3, i) else c
            i, line = _string_end(text, i + len(quote), quote, line)
            continue
        i += 1


def _line_end(text: str, i: int) -> int:
    end = text.find("\n", i)
    return len(text) if end < 0 else end


def _string_end(text: str, i: int, quote: str, line: int) -> tuple[int, int]:
    """Where the string opened by ``quote`` just before ``i`` ends, and the line there. A
    one-line string also ends at the end of its line (tomllib refuses what follows)."""
    escapes = quote[0] == '"'
    n = len(text)
    while i < n:
        c = text[i]
        if escapes and c == "\\":
            i += 2
            continue
        if c == "\n":
            if len(quote) == 1:
                return i, line
            line += 1
        elif text.startswith(quote, i):
            return i + len(quote), line
        i += 1
    return n, line


# ---------------------------------------------------------------------------
# Field readers: each takes the raw TOML value and the field's path, returns the
# value for the model or raises ScenarioError naming the path.


def _fail(where: str, expected: str, raw: object) -> ScenarioError:
    return ScenarioError(f"{where}: must be {expected}, got {_show(raw)}")


def _show(raw: object) -> str:
    """The offending value as the user would recognise it (TOML-ish, short)."""
    if isinstance(raw, bool):
        return "true" if raw else "false"
    if isinstance(raw, str):
        return repr(raw)
    if isinstance(raw, dict):
        return "a table"
    if isinstance(raw, list):
        return f"an array of {len(raw)}"
    return str(raw)


def _is_number(raw: object) -> bool:
    return isinstance(raw, int | float) and not isinstance(raw, bool)


def _number(where: str, raw: object) -> float:
    if not _is_number(raw):
        raise _fail(where, "a number", raw)
    if not math.isfinite(raw):
        raise _fail(where, "a finite number", raw)
    return float(raw)


def _bounded(expected: str, ok: Callable[[float], bool]) -> Callable[[str, object], float]:
    """A number reader that also checks ``ok(value)``; ``expected`` words the rule."""

    def read(where: str, raw: object) -> float:
        value = _number(where, raw)
        if not ok(value):
            raise _fail(where, expected, raw)
        return value

    return read


def _integer(where: str, raw: object) -> int:
    if not isinstance(raw, int) or isinstance(raw, bool) or raw < 1:
        raise _fail(where, "an integer >= 1", raw)
    return raw


def _required(where: str, raw: object) -> int:
    value = _integer(where, raw)
    if not 1 <= value <= MAX_UAVS:
        raise _fail(where, f"an integer in [1, {MAX_UAVS}]", raw)
    return value


def _text(where: str, raw: object) -> str:
    if not isinstance(raw, str):
        raise _fail(where, "a string", raw)
    return raw


def _label(where: str, raw: object) -> str:
    if not isinstance(raw, str) or not raw.strip():
        raise _fail(where, "a non-empty string", raw)
    return raw


def _vec3(where: str, raw: object) -> Vec3:
    if not isinstance(raw, list) or len(raw) != 3:
        raise _fail(where, "an array of 3 numbers [x, y, z]", raw)
    # Components are named by axis, not index, so the path reads the same whatever
    # the convention for counting: position_m[y].
    x, y, z = (_coordinate(f"{where}[{axis}]", c) for axis, c in zip("xyz", raw, strict=True))
    return (x, y, z)


_positive = _bounded("a positive number", lambda v: v > 0)
_coordinate = _bounded(
    f"a coordinate within +-{MAX_COORDINATE_M:g} m", lambda v: abs(v) <= MAX_COORDINATE_M
)
_target_value = _bounded(f"a positive number <= {MAX_VALUE:g}", lambda v: 0 < v <= MAX_VALUE)
_cost = _bounded(f"a number in [0, {MAX_COST_PER_M:g}]", lambda v: 0 <= v <= MAX_COST_PER_M)
_negative = _bounded("a negative number", lambda v: v < 0)
_non_negative = _bounded("a number >= 0", lambda v: v >= 0)
_at_least_one = _bounded("a number >= 1", lambda v: v >= 1)
_dive_angle = _bounded("an angle in (0, pi/2]", lambda v: 0 < v <= math.pi / 2)
# The arc-tangent plan starts from level flight (Table 2: pitch 0); a climbing or
# diving start would need a vertical manoeuvre the model does not plan.
_pitch_angle = _bounded("0 (level flight, as in Table 2)", lambda v: v == 0)

Reader = Callable[[str, object], Any]

# The schema: for every table, its keys in file order with their reader. The keys
# are exactly the model's dataclass fields (tests hold them in sync); defaults come
# from the dataclasses themselves, never from here.
_SCENARIO_KEYS: dict[str, Reader] = {
    "name": _label,
    "description": _text,
    "topology": _label,
    "detonation_multiple": _at_least_one,
    "cost_per_m": _cost,
}
_LIMITS_KEYS: dict[str, Reader] = {
    "max_turn_rate_radps": _positive,
    "max_pitch_rate_radps": _positive,
    "accel_min_mps2": _negative,
    "accel_max_mps2": _positive,
    "max_dive_rad": _dive_angle,
    "v_min_mps": _positive,
    "v_max_mps": _positive,
}
_UAV_KEYS: dict[str, Reader] = {
    "id": _integer,
    "position_m": _vec3,
    "speed_mps": _positive,
    "yaw_rad": _number,
    "pitch_rad": _pitch_angle,
}
_TARGET_KEYS: dict[str, Reader] = {
    "id": _integer,
    "position_m": _vec3,
    "kind": _label,
    "value": _target_value,
    "required": _required,
}
_TOP_KEYS = ("scenario", "limits", "uav", "target")

_MISSING = object()
_Item = TypeVar("_Item", UAVState, Target)


def _defaults(cls: type) -> dict[str, Any]:
    """The model's defaults for ``cls``: field name -> value (fields without one omitted)."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        if f.default is not dataclasses.MISSING:
            out[f.name] = f.default
        elif f.default_factory is not dataclasses.MISSING:
            out[f.name] = f.default_factory()
    return out


def _read_table(
    raw: object, where: str, keys: dict[str, Reader], defaults: dict[str, Any]
) -> dict[str, Any]:
    """Read one TOML table against ``keys``; missing keys take ``defaults``."""
    if not isinstance(raw, dict):
        raise _fail(where, "a table", raw)
    unknown = [k for k in raw if k not in keys]
    if unknown:
        raise ScenarioError(f"{where}: unknown key {unknown[0]!r} (expected: {', '.join(keys)})")
    out: dict[str, Any] = {}
    for key, read in keys.items():
        if key in raw:
            out[key] = read(f"{where}.{key}", raw[key])
        elif defaults.get(key, _MISSING) is not _MISSING:
            out[key] = defaults[key]
        else:
            raise ScenarioError(f"{where}.{key}: missing (this key is required)")
    return out


def _read_array(raw: object, where: str) -> list[object]:
    if raw is _MISSING or raw == []:
        raise ScenarioError(f"{where}: at least one [[{where}]] table is required")
    if not isinstance(raw, list):
        raise _fail(where, f"an array of tables ([[{where}]])", raw)
    return raw


def _read_items(
    raw: object,
    where: str,
    keys: dict[str, Reader],
    cls: type[_Item],
    check: Callable[[str, dict[str, Any]], None] | None = None,
) -> tuple[_Item, ...]:
    """Read ``[[where]]`` tables into ``cls`` values, checked for unique ids, sorted by id.

    ``check(path, fields)`` runs on each table's fields for rules that involve other
    tables (a UAV's speed against the limits).
    """
    defaults = _defaults(cls)
    items: list[_Item] = []
    first_seen: dict[int, int] = {}
    for k, table in enumerate(_read_array(raw, where), start=1):
        path = f"{where}[{k}]"
        fields = _read_table(table, path, keys, defaults)
        if fields["id"] in first_seen:
            raise ScenarioError(
                f"{path}.id: duplicate id {fields['id']} (also {where}[{first_seen[fields['id']]}])"
            )
        first_seen[fields["id"]] = k
        if check is not None:
            check(path, fields)
        items.append(cls(**fields))
    return tuple(sorted(items, key=lambda item: item.id))


def _check_limits(limits: KinematicLimits) -> None:
    if abs(limits.accel_min_mps2) >= limits.accel_max_mps2:
        raise ScenarioError(
            "limits.accel_min_mps2: Eq. 9 needs |accel_min_mps2| < accel_max_mps2, got "
            f"|{limits.accel_min_mps2:g}| >= {limits.accel_max_mps2:g}"
        )
    if limits.v_min_mps >= limits.v_max_mps:
        raise ScenarioError(
            f"limits.v_max_mps: must exceed v_min_mps = {limits.v_min_mps:g}, "
            f"got {limits.v_max_mps:g}"
        )


def _speed_within(limits: KinematicLimits) -> Callable[[str, dict[str, Any]], None]:
    """A per-UAV check: the start speed lies inside the limits' speed envelope."""
    lo, hi = limits.v_min_mps, limits.v_max_mps

    def check(path: str, fields: dict[str, Any]) -> None:
        if not lo <= fields["speed_mps"] <= hi:
            raise ScenarioError(
                f"{path}.speed_mps: must lie within [v_min_mps, v_max_mps] = "
                f"[{lo:g}, {hi:g}], got {fields['speed_mps']:g}"
            )

    return check


def parse_scenario(
    text: str, *, source: str = "<string>", default_name: str | None = None
) -> Scenario:
    """Parse and validate a scenario from TOML text.

    Parameters
    ----------
    text : the TOML document.
    source : how to name the document in error messages (a path, or ``<string>``).
    default_name : the scenario name when ``[scenario].name`` is absent; with
        ``None`` the name is required.

    Returns
    -------
    The validated :class:`~scenarios.model.Scenario`, UAVs and targets sorted by id.

    Raises
    ------
    ScenarioError
        Malformed TOML (with tomllib's line and column) or any invalid field; the
        message starts with ``source`` and names the field.
    """
    try:
        check_toml_depth(text)
        doc = tomllib.loads(text)
    except (tomllib.TOMLDecodeError, ScenarioError) as err:
        raise ScenarioError(f"{source}: invalid TOML: {err}") from None
    try:
        return _build(doc, default_name)
    except ScenarioError as err:
        raise ScenarioError(f"{source}: {err}") from None


def _build(doc: dict[str, Any], default_name: str | None) -> Scenario:
    unknown = [k for k in doc if k not in _TOP_KEYS]
    if unknown:
        raise ScenarioError(
            f"unknown top-level key {unknown[0]!r} (expected: {', '.join(_TOP_KEYS)})"
        )
    scenario_defaults = _defaults(Scenario)
    if default_name is not None:
        scenario_defaults["name"] = default_name
    head = _read_table(doc.get("scenario", {}), "scenario", _SCENARIO_KEYS, scenario_defaults)
    limits = KinematicLimits(
        **_read_table(doc.get("limits", {}), "limits", _LIMITS_KEYS, _defaults(KinematicLimits))
    )
    _check_limits(limits)
    uavs = _read_items(doc.get("uav", _MISSING), "uav", _UAV_KEYS, UAVState, _speed_within(limits))
    targets = _read_items(doc.get("target", _MISSING), "target", _TARGET_KEYS, Target)
    check_size(len(uavs), len(targets), "the file")
    return Scenario(uavs=uavs, targets=targets, limits=limits, **head)


def check_size(n_uavs: int, n_targets: int, what: str) -> None:
    """Raise :class:`ScenarioError` if a scenario would exceed :data:`MAX_UAVS` or
    :data:`MAX_TARGETS` (``what`` names it in the message)."""
    if n_uavs > MAX_UAVS:
        raise ScenarioError(f"{what} has {n_uavs} UAVs; at most {MAX_UAVS} are supported")
    if n_targets > MAX_TARGETS:
        raise ScenarioError(f"{what} has {n_targets} targets; at most {MAX_TARGETS} are supported")


def load_scenario(path: str | os.PathLike[str]) -> Scenario:
    """Read and validate a scenario file.

    Parameters
    ----------
    path : a TOML file in the format of this module; its stem names the scenario
        when ``[scenario].name`` is absent.

    Returns
    -------
    The validated :class:`~scenarios.model.Scenario`.

    Raises
    ------
    ScenarioError
        The file is missing or unreadable, is not UTF-8 TOML, or has an invalid field.
    """
    p = Path(path)
    try:
        text = read_input_file(p)
    except FileNotFoundError:
        raise ScenarioError(f"{p}: no such scenario file") from None
    except ScenarioError as err:
        raise ScenarioError(f"{p}: cannot read scenario file: {err}") from None
    return parse_scenario(text, source=str(p), default_name=p.stem)


def scenario_warnings(scenario: Scenario) -> list[str]:
    """Legal but hopeless parts of a scenario, one sentence each (empty if none).

    Parameters
    ----------
    scenario : any scenario (from a file or built in).

    Returns
    -------
    Warnings: targets that need more UAVs than exist, UAVs whose detonation speed
    ``detonation_multiple * speed_mps`` is above ``v_max_mps`` (they can strike nothing).
    """
    out: list[str] = []
    for t in scenario.targets:
        if t.required > scenario.n_uavs:
            out.append(
                f"target {t.id} needs {t.required} UAVs but the scenario has "
                f"{scenario.n_uavs}; it can never be destroyed"
            )
    v_max = scenario.limits.v_max_mps
    for u in scenario.uavs:
        v_detonate = scenario.detonation_multiple * u.speed_mps
        if v_detonate > v_max:
            out.append(
                f"uav {u.id}: detonation speed {v_detonate:g} m/s exceeds v_max_mps = "
                f"{v_max:g}; it cannot strike any target"
            )
    return out


# ---------------------------------------------------------------------------
# Writing. No third-party TOML writer: the format is four flat tables, and writing
# it by hand keeps the key order of the schema and the exact float values.


def _toml_string(s: str) -> str:
    """A TOML basic string: escape quote, backslash and every control character."""
    short = {
        '"': '\\"',
        "\\": "\\\\",
        "\b": "\\b",
        "\t": "\\t",
        "\n": "\\n",
        "\f": "\\f",
        "\r": "\\r",
    }
    out = []
    for ch in s:
        if ch in short:
            out.append(short[ch])
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04X}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _toml_value(value: object) -> str:
    """Format one model value (string, id/count, number or position) as TOML."""
    if isinstance(value, str):
        return _toml_string(value)
    if isinstance(value, tuple):
        return "[" + ", ".join(_toml_value(c) for c in value) + "]"
    if isinstance(value, Integral) and not isinstance(value, bool):
        return str(int(value))
    # repr of a float is the shortest string that reads back to the same float, and
    # its spellings (1e-05, inf, nan) are all TOML floats.
    return repr(float(value))  # type: ignore[arg-type]


def dump_scenario(scenario: Scenario) -> str:
    """Write a scenario as TOML in this module's format, every key explicit.

    Parameters
    ----------
    scenario : the scenario to write.

    Returns
    -------
    TOML text such that ``parse_scenario(dump_scenario(s)) == s`` for every valid ``s``.
    """
    sections: list[tuple[str, dict[str, Reader], object]] = [
        ("[scenario]", _SCENARIO_KEYS, scenario),
        ("[limits]", _LIMITS_KEYS, scenario.limits),
        *(("[[uav]]", _UAV_KEYS, u) for u in scenario.uavs),
        *(("[[target]]", _TARGET_KEYS, t) for t in scenario.targets),
    ]
    blocks = ["# uav-netsim scenario (units in the key names; see scenarios/loader.py)"]
    for header, keys, obj in sections:
        lines = [header, *(f"{key} = {_toml_value(getattr(obj, key))}" for key in keys)]
        blocks.append("\n".join(lines))
    return "\n\n".join(blocks) + "\n"
