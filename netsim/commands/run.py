"""``netsim run``: simulate one decision and report it (summary, JSON, export files).

Outputs are never overwritten by surprise: the default recording is named by the
run's scenario, protocol, seed and digest (every option and the scenario's content,
:func:`netsim.runner.config.run_digest`), so two different runs never share a file and the
same run replaces its own (saying so); ``--record FILE`` and ``--export DIR`` refuse
an existing target unless ``--force``. Every output is checked before the run starts,
so an unwritable path costs a line, not a whole simulation.

Exit status: 0, or 2 for bad input (one line on stderr), or 3 with ``--strict`` when
the run did not converge.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import math
import os
import re
import shlex
import sys
from pathlib import Path
from typing import Any

from netsim.commands.options import add_fixed_options, fixed_options
from netsim.commands.runfile import dump_run
from netsim.commands.values import nonempty
from netsim.errors import UserError
from netsim.flight.outcome import NOT_CHOSEN
from netsim.runner import RunConfig, RunResult, run
from netsim.runner.checks import check_config, parse_kill
from netsim.runner.config import PROTOCOLS, run_digest
from netsim.runner.report import collision_warning
from scenarios.builtin import get_scenario
from scenarios.loader import dump_scenario, scenario_warnings

DEFAULTS = RunConfig()
NOT_CONVERGED_EXIT = 3
EXPORT_FILES = (
    "run.toml",
    "scenario.toml",
    "engagement.csv",
    "decision.json",
    "metrics.json",
    "trajectories.csv",
    "outcome.csv",
)


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "run",
        help="simulate one decision on a scenario and report it",
        description="Run the swarm's decision over a simulated network, score it against "
        "the exact optimum, fly and record it, and report it. Channel values are "
        "MODEL:PARAMS in seconds. Exit status 3 with --strict when it did not converge.",
    )
    p.add_argument(
        "--config",
        type=nonempty,
        metavar="RUN.toml",
        help="take every option from a run file (as --export writes it); options given "
        "here as well override the file's",
    )
    add_run_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON document instead")
    p.add_argument(
        "--export",
        type=nonempty,
        metavar="DIR",
        help=f"write {', '.join(EXPORT_FILES)} (re-run with --config DIR/run.toml)",
    )
    p.add_argument(
        "--record",
        type=nonempty,
        metavar="FILE.rrd",
        help="Rerun recording of the decision and the flight (default: "
        "runs/<scenario>_<protocol>_seed<N>_<digest>.rrd)",
    )
    p.add_argument("--no-record", action="store_true", help="do not write a recording")
    p.add_argument("--force", action="store_true", help="overwrite --record/--export targets")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors (and --json)")
    p.add_argument(
        "--strict",
        action="store_true",
        help=f"exit with status {NOT_CONVERGED_EXIT} when the run did not converge",
    )
    p.set_defaults(func=main)


def _bitrate(text: str) -> float | None:
    """``--bitrate``: bit/s, or inf/none/unlimited (as ``netsim sweep`` takes it)."""
    if text.strip().lower() in ("inf", "none", "unlimited"):
        return None
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected bit/s or inf, got {text!r}") from None
    return None if math.isinf(value) and value > 0 else value


def add_run_options(p: argparse.ArgumentParser) -> None:
    """The options that describe one run."""
    p.add_argument(
        "--scenario",
        type=nonempty,
        help="built-in name or TOML path (default: paper, or the "
        "scenario named by --topology swarmA/swarmB)",
    )
    p.add_argument(
        "--topology",
        type=nonempty,
        help="swarmA, swarmB, complete, line, ring, grid, er:P, knn:K, "
        "disk:R (default: the scenario's own)",
    )
    p.add_argument(
        "--protocol",
        default=DEFAULTS.protocol,
        choices=PROTOCOLS,
        help="dcsdm: the paper's exchange; dcsdm-vector: its full-information variant; "
        "cbaa: the consensus-based auction (default %(default)s)",
    )
    p.add_argument(
        "--latency",
        type=nonempty,
        default=DEFAULTS.latency,
        help="const:S, uniform:LO:HI, exp:MEAN, lognormal:MEDIAN:SIGMA (default %(default)s)",
    )
    p.add_argument(
        "--loss",
        type=float,
        default=DEFAULTS.loss,
        metavar="P",
        help="loss probability per reception (default %(default)s)",
    )
    p.add_argument(
        "--bitrate",
        type=_bitrate,
        metavar="BPS",
        help="transmitter bitrate, bit/s; inf = unlimited (default unlimited)",
    )
    p.add_argument(
        "--seed",
        type=int,
        default=DEFAULTS.seed,
        help="seed of the run's one random generator, >= 0 (default %(default)s)",
    )
    p.add_argument(
        "--kill",
        type=nonempty,
        action="append",
        default=[],
        metavar="UAV@T",
        help="kill UAV (its scenario id, from 1) at time T seconds; repeatable, once per "
        "UAV (default: none)",
    )
    p.add_argument(
        "--cut",
        type=nonempty,
        action="append",
        default=[],
        metavar="A-B@T1[:T2]",
        help="take the link between UAVs A and B (scenario ids) down from T1 to T2 seconds "
        "(for good without T2); repeatable (default: none)",
    )
    p.add_argument(
        "--jam",
        type=nonempty,
        action="append",
        default=[],
        metavar="X,Y,R@T1[:T2]",
        help="lose every reception inside the circle of radius R m about (X, Y) m from T1 "
        "to T2 seconds (for good without T2); repeatable (default: none)",
    )
    add_fixed_options(p)


def config_from_args(args: argparse.Namespace) -> RunConfig:
    """Turn parsed options into a :class:`RunConfig` (validating what argparse cannot)."""
    name = args.scenario
    if name is None:
        name = args.topology if args.topology in ("swarmA", "swarmB") else DEFAULTS.scenario
    scenario = get_scenario(name)
    kills = tuple(parse_kill(text, scenario) for text in args.kill)
    config = RunConfig(
        scenario=name,
        topology=args.topology,
        latency=args.latency,
        loss=args.loss,
        bitrate_bps=args.bitrate,
        protocol=args.protocol,
        seed=args.seed,
        kills=kills,
        cuts=tuple(args.cut),
        jams=tuple(args.jam),
        **fixed_options(args),
    )
    check_config(config)
    if not getattr(args, "quiet", False):
        for warning in scenario_warnings(scenario):
            print(f"netsim: warning: {warning}", file=sys.stderr)
    return config


def main(args: argparse.Namespace) -> int:
    config = config_from_args(args)
    scenario = get_scenario(config.scenario)
    record = None
    recording_s = None
    created: list[Path] = []
    try:
        if args.export:
            _prepare_export(Path(args.export), created, force=args.force)
        if not args.no_record:
            record = Path(args.record) if args.record else default_recording_path(config, scenario)
            replaced = _prepare_file(
                record, "--record", created, force=args.force or not args.record
            )
            config = dataclasses.replace(config, log_transmissions=True)
    except UserError:
        for directory in reversed(created):  # a refused run leaves nothing behind
            directory.rmdir()
        raise
    result = run(config)
    document = result.to_json()
    document["command_line"] = shlex.join(getattr(args, "command_line", ["netsim", "run"]))
    if record is not None:
        from netsim.recording import write_recording  # rerun only when recording

        recording_s = write_recording(result, result.flight, record).wall_s
        document["recording"] = str(record)
    if args.export:
        export(result, document, Path(args.export))
    if args.json:
        print(json.dumps(document, indent=2, allow_nan=False))
    elif not args.quiet:
        print(summary(result, document, recording_s=recording_s))
        if args.export:
            print(
                f"exported to {args.export}/ (re-run: netsim run --config {args.export}/run.toml)"
            )
        if record is not None:
            how = " (replaced the earlier run of the same options)" if replaced else ""
            print(f"recording: {record}{how}  (open it with: netsim view {record})")
    return NOT_CONVERGED_EXIT if args.strict and not result.converged else 0


def default_recording_path(config: RunConfig, scenario: Any) -> Path:
    """``runs/<scenario>_<protocol>_seed<N>_<digest>.rrd``, the scenario name made file-safe."""
    stem = re.sub(r"[^A-Za-z0-9_.-]+", "-", scenario.name).strip("-")
    digest = run_digest(config, scenario)
    return Path("runs") / f"{stem}_{config.protocol}_seed{config.seed}_{digest}.rrd"


def _make_dirs(directory: Path, created: list[Path], option: str) -> None:
    """``mkdir -p directory``, appending each directory it creates to ``created``."""
    lineage = (directory, *directory.parents)
    blocked = next((d for d in lineage if d.exists() and not d.is_dir()), None)
    if blocked is not None:
        raise UserError(f"{option} {directory}: {blocked} is a file, not a directory")
    try:
        for d in reversed([d for d in lineage if not d.exists()]):
            d.mkdir()
            created.append(d)
    except OSError as err:
        why = f"cannot create the directory ({err.strerror})"
        raise UserError(f"{option} {directory}: {why}") from None


def _prepare_file(path: Path, option: str, created: list[Path], *, force: bool) -> bool:
    """Make sure ``path`` can be written before the run; True if it exists (and may go).

    Only a regular file is written: a device such as ``/dev/full`` would fail only once
    the whole run is done. Directories it creates for it are appended to ``created``.
    """
    try:
        if path.is_dir():
            raise UserError(f"{option} {path}: is a directory")
        exists = path.exists()
        if exists and not path.is_file():
            raise UserError(f"{option} {path}: not a regular file")
        if exists and not force:
            raise UserError(f"{option} {path}: exists (--force to overwrite it)")
        _make_dirs(path.parent, created, option)
        with open(path, "ab"):
            pass
        if not exists:
            path.unlink()
        return exists
    except OSError as err:
        raise UserError(f"{option} {path}: cannot write it ({err.strerror})") from None


def _prepare_export(directory: Path, created: list[Path], *, force: bool) -> None:
    """Make sure ``directory`` can take an export: a new directory, or with ``force`` an
    existing one (an earlier export in it is overwritten)."""
    try:
        if directory.is_dir() and not force:
            earlier = [name for name in EXPORT_FILES if (directory / name).exists()]
            what = f"holds an earlier run ({earlier[0]})" if earlier else "exists"
            raise UserError(f"--export {directory}: {what}; --force to write into it")
        _make_dirs(directory, created, "--export")
        for name in EXPORT_FILES:
            if (directory / name).is_dir():
                raise UserError(f"--export {directory}: {name} is a directory")
    except OSError as err:
        raise UserError(f"--export {directory}: cannot create it ({err.strerror})") from None
    if not os.access(directory, os.W_OK):
        raise UserError(f"--export {directory}: cannot write in it")


def summary(result: RunResult, d: dict[str, Any], *, recording_s: float | None = None) -> str:
    """A short human summary of a run, from its JSON document ``d``.

    ``recording_s``, the wall time (s) spent writing its recording, counts in the wall time.
    """
    s = result.scenario
    net, msg, ben = d["network"], d["messages"], d["benefit"]
    comps = len(net["components"])
    diameter = "disconnected" if net["diameter"] is None else f"diameter {net['diameter']}"
    lines = [
        f"scenario {s.name}: {s.n_uavs} UAVs, {s.n_targets} targets; protocol {d['protocol']}",
        f"network {d['channel']['topology']}: {net['nodes']} nodes, {net['edges']} edges, "
        f"{comps} component{'s' * (comps != 1)}, {diameter} at t = 0"
        + (f"; {net['link_changes']} link changes while deciding" if net["link_changes"] else ""),
        "settings: " + (", ".join(non_default_settings(d["config"])) or "all defaults"),
    ]
    kills = d["config"]["kills"]
    if kills:
        lines.append("killed: " + ", ".join(f"UAV {u} at {t:g} s" for u, t in kills))
    decided = d["decision_time_s"]
    decided_text = "no UAV decided" if decided is None else f"decision time {decided:.3f} s"
    if d["converged"]:
        lines.append(f"converged at {d['end_time_s']:.3f} s simulated ({decided_text})")
    else:
        lines.append(
            f"DID NOT CONVERGE: stopped at {d['end_time_s']:.3f} s ({d['end_reason']}; "
            f"{decided_text})"
        )
        lines += [f"  - {problem}" for problem in d["problems"]]
    attempts = msg["receptions"] + msg["dropped"]
    lost = f" ({msg['dropped'] / attempts:.0%} of receptions)" if attempts else ""
    lines.append(
        f"messages: {msg['originated']} originated, {msg['transmissions']} transmissions, "
        f"{msg['receptions']} receptions, {msg['dropped']} dropped{lost}, "
        + "".join(f"{msg[k]} {k}, " for k in ("jammed", "collisions", "faded") if msg[k])
        + f"{msg['bytes']} bytes (largest frame {msg['max_frame_bytes']} B)"
    )
    if msg["busy_share"] is not None:
        lines.append(
            f"medium: busy {msg['busy_share']:.0%} of the time at a UAV; {msg['deferrals']} "
            f"deferrals, {msg['backoff_s']:.3f} s of backoff"
            + (
                f"; unicast: {msg['acks']} ACKs, {msg['retries']} retries, "
                f"{msg['unacked']} given up"
                if msg["acks"] or msg["retries"] or msg["unacked"]
                else ""
            )
        )
    warning = collision_warning(msg["receptions"], msg["collisions"])
    if warning:
        lines.append(warning)
    lines.append("decision:")
    for target in s.targets:
        team = d["assignment"].get(str(target.id), [])
        who = ", ".join(f"UAV {u}" for u in team) or "-"
        lines.append(
            f"  T{target.id} ({target.kind}, V={target.value:g}, N={target.required}): {who}"
        )
    if d["unassigned_uavs"]:
        lines.append("  reserve: " + ", ".join(f"UAV {u}" for u in d["unassigned_uavs"]))
    ratio = "n/a" if ben["ratio"] is None else f"{ben['ratio']:.3f}"
    g = "n/a" if ben["G"] is None else f"{ben['G']:.2f}"
    lines.append(
        f"benefit: G = {g}, G* = {ben['G_opt']:.2f}, G/G* = {ratio} (Eq. 18: {ben['eq18']:.2f})"
    )
    match = "matches" if d["reference"]["matches"] else "differs from"
    lines.append(f"reference: {match} the perfect-information decision of t = 0")
    if "outcome" in d:
        lines += outcome_lines(d["outcome"])
    parts = "engagement, simulation, optimum, flight" + (", recording" if recording_s else "")
    lines.append(f"wall time: {result.wall_s + (recording_s or 0.0):.2f} s ({parts})")
    agreement = d["agreement"]
    if agreement["views"] > 1:
        knew = agreement["knew_disagreement"]
        lines.append(
            f"agreement: {agreement['views']} different views of the decision; "
            f"{knew} UAV{'s' * (knew != 1)} knew they disagreed with a neighbour"
        )
        for comp in agreement["per_component"] if comps > 1 else []:
            chosen = "; ".join(f"T{t}: {v}" for t, v in comp["assignment"].items()) or "nothing"
            views = "" if comp["views"] <= 1 else f" ({comp['views']} views within it)"
            lines.append(f"  component {comp['uavs']}: {chosen}{views}")
    for key, label in (("over_struck", "over-struck"), ("under_struck", "under-struck")):
        if agreement[key]:
            lines.append(
                f"{label}: " + ", ".join(f"T{t} by {n}" for t, n in agreement[key].items())
            )
    if agreement["decided_alone"]:
        lines.append("decided alone: " + ", ".join(f"UAV {u}" for u in agreement["decided_alone"]))
    lines.append("violations: " + ("none" if not d["violations"] else ""))
    lines += [f"  - {v}" for v in d["violations"]]
    return "\n".join(lines)


def outcome_lines(outcome: dict[str, Any]) -> list[str]:
    """The summary's lines on the strike as flown (the JSON ``outcome`` block)."""
    n = len(outcome["targets"])
    mission = outcome["mission_time_s"]
    when = "nothing struck" if mission is None else f"mission time {mission:.2f} s"
    path = outcome["path_m"]
    lines = [
        f"outcome: {outcome['targets_struck']} of {n} targets struck, {when}, realised G = "
        f"{outcome['realised_G']:.2f}; strikers flew {path['deciding']:.0f} m while deciding, "
        f"{path['loitering']:.0f} m loitering, {path['striking']:.0f} m striking"
    ]
    for wave in outcome["waves"]:
        chosen = "; ".join(
            f"T{t}: {', '.join(f'UAV {u}' for u in team)}" for t, team in wave["assignment"].items()
        )
        lines.append(
            f"  restrike at {wave['start_s']:.2f} s ({wave['cause']}): "
            f"{len(wave['uavs'])} UAVs over {len(wave['targets'])} targets, "
            f"{wave['end_reason']}; {chosen or 'nobody committed'}"
        )
    lost = [
        (t, v["reason"])
        for t, v in outcome["targets"].items()
        if v["reason"] not in ("", NOT_CHOSEN)
    ]
    if lost:
        lines.append("  lost: " + ", ".join(f"T{t} ({why})" for t, why in lost))
    return lines


_UNITS = {"_s": " s", "_bps": " bit/s", "_bytes": " B"}


def non_default_settings(config: dict[str, Any]) -> list[str]:
    """``option value`` for every option of a run that differs from its default."""
    defaults = RunConfig()
    shown = []
    for name, value in config.items():
        if name in ("scenario", "kills", "fly", "protocol") or value == getattr(defaults, name):
            continue
        if isinstance(value, list) and value == list(getattr(defaults, name)):
            continue
        unit = next((u for suffix, u in _UNITS.items() if name.endswith(suffix)), "")
        label = name.removesuffix("_s").removesuffix("_bps").removesuffix("_bytes")
        shown.append(f"{label.replace('_', ' ')} {value if value is not None else 'none'}{unit}")
    return shown


def export(result: RunResult, document: dict[str, Any], directory: Path) -> None:
    """Write the run's files (:data:`EXPORT_FILES`) into ``directory``.

    ``run.toml`` and ``scenario.toml`` repeat the run: ``netsim run --config
    DIR/run.toml`` gives the same JSON (``command_line``, ``scenario_source`` and
    ``config.scenario`` aside: they name the exported file).
    """
    (directory / "scenario.toml").write_text(dump_scenario(result.scenario))
    (directory / "run.toml").write_text(dump_run(result.config, "scenario.toml"))
    _write_csv(directory / "engagement.csv", result.engagement.rows())
    p = result.problem
    decision = {
        "assignment": document["assignment"],
        "unassigned_uavs": document["unassigned_uavs"],
        "uavs": {
            str(p.uav_ids[k]): {
                "target": None if j is None else p.target_ids[j],
                "commit_time_s": document["commit_time_s"].get(str(p.uav_ids[k])),
            }
            for k, j in enumerate(result.assignment)
        },
    }
    _write_json(directory / "decision.json", decision)
    _write_json(directory / "metrics.json", document)
    if result.flight is not None:
        _write_csv(directory / "trajectories.csv", result.flight.trajectory_rows())
    if "outcome" in document:
        _write_csv(
            directory / "outcome.csv",
            [
                {
                    "target": int(target),
                    "struck": t["struck"],
                    "reason": t["reason"],
                    "strike_time_s": math.nan if t["strike_time_s"] is None else t["strike_time_s"],
                    "strikers": " ".join(map(str, t["strikers"])),
                    "arrived": " ".join(map(str, t["arrived"])),
                }
                for target, t in document["outcome"]["targets"].items()
            ],
        )


def _write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    """A tidy CSV; NaN (an infeasible pair, a UAV that has landed) is an empty cell."""
    with open(path, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        for row in rows:
            writer.writerow(
                {k: "" if isinstance(v, float) and math.isnan(v) else v for k, v in row.items()}
            )


def _write_json(path: Path, data: Any) -> None:
    path.write_text(json.dumps(data, indent=2, allow_nan=False) + "\n")
