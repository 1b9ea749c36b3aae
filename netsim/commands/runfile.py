"""The run file: every option of one run, as TOML, read back by ``netsim run --config``.

``netsim run --export DIR`` writes ``DIR/run.toml`` beside ``DIR/scenario.toml``, so a
run can be repeated from its outputs alone: ``netsim run --config DIR/run.toml``
gives the same JSON document (only ``command_line``, ``scenario_source`` and
``config.scenario`` differ: they name the file instead of the original scenario).
Options given on the command line next to ``--config`` override the file's.

Format: one ``[run]`` table whose keys are :class:`~netsim.runner.RunConfig`'s
fields, units in the names::

    [run]
    scenario = "scenario.toml"   # a built-in name, or a file relative to this one
    topology = "disk:25"         # absent: the scenario's own
    protocol = "dcsdm"
    latency = "const:0.005"
    latency_per_link = false
    processing_s = 0.0
    loss = 0.0
    burst = "ge:0.05:0.3:0.9"    # absent: independent losses
    bitrate_bps = 250000.0       # absent: unlimited
    mtu_bytes = 1500
    ttl = 16
    routing = "flood"
    seed = 0
    until_s = 300.0
    round_timeout_s = 1.0
    resend_interval_s = 0.05
    relay = "all"                # or "backbone" (DCSDM)
    transport = "paced"          # or "flood" (no jitter on a shared radio)
    kills = [[8, 0.039]]         # [UAV id, seconds], any number
    static_topology = false
    stale_information = false
    cuts = ["2-3@0.1:0.5"]       # as --cut takes them, any number
    jams = ["0,120,50@0.2"]      # as --jam takes them, any number
    restrike = true
    restrike_detection_s = 0.5
    mac = "csma"                 # none (default), aloha, slotted-aloha, csma
    slot_s = 2e-05               # absent: the MAC's default
    difs_s = 5e-05
    cw_slots = 32
    sifs_s = 1e-05               # CSMA unicast: gap before the ACK,
    ack_bytes = 14               # its size,
    retry_limit = 7              # retransmissions before a frame is given up,
    cw_max_slots = 1024          # the largest window
    cw_counting = "dcf"          # or "bianchi": how the backoff counts down
    reception = "logdistance"    # disk (default) or logdistance, with:
    tx_power_dbm = 20.0
    reference_loss_db = 40.0
    path_loss_exponent = 2.7
    noise_dbm = -95.0
    sinr_threshold_db = 10.0
    fading = "rayleigh"          # none, rayleigh, nakagami:M
    sensing_range_m = 400.0      # absent: carrier sense reaches the graph neighbours
    capture = "first"            # the disk model's overlaps: first (default) or none

Every key may be left out (its default applies); an unknown key, a wrong type or a
file that is not TOML is one :class:`RunFileError` naming the key.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any

from netsim.errors import UserError
from scenarios.loader import ScenarioError, check_toml_depth, read_input_file

# RunConfig field -> the ``netsim run`` option's argparse dest, and the TOML types taken.
FIELDS: dict[str, tuple[str, tuple[type, ...]]] = {
    "scenario": ("scenario", (str,)),
    "topology": ("topology", (str,)),
    "protocol": ("protocol", (str,)),
    "latency": ("latency", (str,)),
    "latency_per_link": ("latency_per_link", (bool,)),
    "processing_s": ("processing", (int, float)),
    "loss": ("loss", (int, float)),
    "burst": ("burst", (str,)),
    "bitrate_bps": ("bitrate", (int, float)),
    "mtu_bytes": ("mtu", (int,)),
    "ttl": ("ttl", (int,)),
    "routing": ("routing", (str,)),
    "seed": ("seed", (int,)),
    "until_s": ("until", (int, float)),
    "round_timeout_s": ("round_timeout", (int, float)),
    "resend_interval_s": ("resend_interval", (int, float)),
    "relay": ("relay", (str,)),
    "dcsdm_reading": ("dcsdm_reading", (str,)),
    "transport": ("transport", (str,)),
    "kills": ("kill", (list,)),
    "static_topology": ("static_topology", (bool,)),
    "stale_information": ("stale_information", (bool,)),
    "cuts": ("cut", (list,)),
    "jams": ("jam", (list,)),
    "mac": ("mac", (str,)),
    "slot_s": ("slot", (int, float)),
    "difs_s": ("difs", (int, float)),
    "cw_slots": ("cw", (int,)),
    "sifs_s": ("sifs", (int, float)),
    "ack_bytes": ("ack_bytes", (int,)),
    "retry_limit": ("retry_limit", (int,)),
    "cw_max_slots": ("cw_max", (int,)),
    "cw_counting": ("cw_counting", (str,)),
    "reception": ("reception", (str,)),
    "tx_power_dbm": ("tx_power", (int, float)),
    "reference_loss_db": ("reference_loss", (int, float)),
    "path_loss_exponent": ("path_loss_exponent", (int, float)),
    "noise_dbm": ("noise", (int, float)),
    "sinr_threshold_db": ("sinr_threshold", (int, float)),
    "fading": ("fading", (str,)),
    "sensing_range_m": ("sensing_range", (int, float)),
    "capture": ("capture", (str,)),
    "restrike": ("no_restrike", (bool,)),
    "restrike_detection_s": ("restrike_detection", (int, float)),
}


class RunFileError(UserError, ValueError):
    """A run file that cannot be read; the message names the file and the key."""


def dump_run(config: Any, scenario: str) -> str:
    """The ``run.toml`` of ``config`` (a :class:`~netsim.runner.RunConfig`).

    Parameters
    ----------
    config : the run's configuration.
    scenario : what the file's ``scenario`` key says (a built-in name or a path
        relative to where the file will be).

    Returns
    -------
    TOML text; :func:`load_run` of it gives ``config`` back (``fly`` and the log
    switches are not options of a run file).
    """
    lines = ["# netsim run --config this file: every option of one run", "[run]"]
    for field in FIELDS:
        value = scenario if field == "scenario" else getattr(config, field)
        if value is None:
            continue
        if field == "kills":
            items = ", ".join(f"[{uav}, {_float(t)}]" for uav, t in value)
            lines.append(f"kills = [{items}]")
        elif field in ("cuts", "jams"):
            lines.append(f"{field} = [{', '.join(_string(spec) for spec in value)}]")
        elif isinstance(value, bool):
            lines.append(f"{field} = {'true' if value else 'false'}")
        elif isinstance(value, int):
            lines.append(f"{field} = {value}")
        elif isinstance(value, float):
            lines.append(f"{field} = {_float(value)}")
        else:
            lines.append(f"{field} = {_string(value)}")
    return "\n".join(lines) + "\n"


def load_run(path: str | Path) -> dict[str, Any]:
    """The options of a run file, as ``netsim run``'s argparse values (dest -> value).

    A relative ``scenario`` path is resolved against the file's directory (a built-in
    name is kept as it is); ``kills`` become ``UAV@T`` strings, as ``--kill`` takes them.

    Raises
    ------
    RunFileError : unreadable file (or not a regular file, or larger than
        :data:`scenarios.loader.MAX_FILE_BYTES`), not TOML (or nested deeper than
        :data:`scenarios.loader.MAX_TOML_DEPTH`), unknown key or wrong type.
    """
    path = Path(path)
    try:
        text = read_input_file(path)
    except FileNotFoundError:
        raise RunFileError(f"--config {path}: cannot read it (no such file)") from None
    except ScenarioError as err:
        raise RunFileError(f"--config {path}: {err}") from None
    try:
        check_toml_depth(text)
        document = tomllib.loads(text)
    except (ScenarioError, tomllib.TOMLDecodeError) as err:
        raise RunFileError(f"--config {path}: not a TOML run file ({err})") from None
    extra = set(document) - {"run"}
    if extra or not isinstance(document.get("run"), dict):
        raise RunFileError(f"--config {path}: expected one [run] table, found {sorted(document)}")
    values: dict[str, Any] = {}
    for key, value in document["run"].items():
        if key not in FIELDS:
            raise RunFileError(
                f"--config {path}: [run].{key} is not an option (known: {', '.join(FIELDS)})"
            )
        dest, types = FIELDS[key]
        if (isinstance(value, bool) and bool not in types) or not isinstance(value, types):
            names = " or ".join(t.__name__ for t in types)
            raise RunFileError(f"--config {path}: [run].{key} must be {names}, got {value!r}")
        if key == "kills":
            values[dest] = [_kill(path, item) for item in value]
        elif key == "restrike":
            values[dest] = not value  # the option says the opposite: --no-restrike
        elif key in ("cuts", "jams"):
            if not all(isinstance(item, str) for item in value):
                raise RunFileError(f"--config {path}: [run].{key} items are strings, got {value!r}")
            values[dest] = list(value)
        elif key == "scenario" and _is_file_reference(value):
            values[dest] = str((path.parent / value).resolve())
        else:
            values[dest] = float(value) if float in types and not isinstance(value, bool) else value
    return values


def _kill(path: Path, item: Any) -> str:
    ok = (
        isinstance(item, list)
        and len(item) == 2
        and isinstance(item[0], int)
        and not isinstance(item[0], bool)
        and isinstance(item[1], int | float)
        and not isinstance(item[1], bool)
    )
    if not ok:
        raise RunFileError(
            f"--config {path}: [run].kills items are [UAV id, seconds], got {item!r}"
        )
    return f"{item[0]}@{item[1]!r}"


def _is_file_reference(value: str) -> bool:
    """Scenario files end in .toml; built-in names never do."""
    return value.endswith(".toml")


def _float(x: float) -> str:
    if not math.isfinite(x):
        raise ValueError(f"a run file holds finite numbers only, got {x}")
    return repr(float(x))


def _string(s: str) -> str:
    escaped = s.replace("\\", "\\\\").replace('"', '\\"')
    return f'"{escaped}"'
