"""``netsim run``: simulate one decision and report it (summary, JSON, export files)."""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import math
import re
import sys
from pathlib import Path
from typing import Any

from netsim.commands.options import add_fixed_options, fixed_options
from netsim.errors import UserError
from netsim.runner import PROTOCOLS, RunConfig, RunResult, parse_kill, run
from scenarios.builtin import get_scenario
from scenarios.loader import scenario_warnings

DEFAULTS = RunConfig()


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "run",
        help="simulate one decision on a scenario and report it",
        description="Run the swarm's decision over a simulated network, score it against "
        "the exact optimum and report it. Channel values are MODEL:PARAMS in seconds.",
    )
    add_run_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON document instead")
    p.add_argument(
        "--export",
        metavar="DIR",
        help="write scenario, engagement, decision, metrics, trajectories",
    )
    p.add_argument(
        "--record",
        metavar="FILE.rrd",
        help="Rerun recording of the decision and the flight (default: runs/<scenario>_<protocol>"
        "_seed<N>.rrd)",
    )
    p.add_argument("--no-record", action="store_true", help="do not write a recording")
    p.set_defaults(func=main)


def add_run_options(p: argparse.ArgumentParser) -> None:
    """The options that describe one run (shared with the study commands)."""
    p.add_argument(
        "--scenario",
        help="built-in name or TOML path (default: paper, or the "
        "scenario named by --topology swarmA/swarmB)",
    )
    p.add_argument(
        "--topology",
        help="swarmA, swarmB, complete, line, ring, grid, er:P, knn:K, "
        "disk:R (default: the scenario's own)",
    )
    p.add_argument("--protocol", default=DEFAULTS.protocol, choices=PROTOCOLS)
    p.add_argument(
        "--latency",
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
    p.add_argument("--bitrate", type=float, metavar="BPS", help="transmitter bitrate, bit/s")
    p.add_argument("--seed", type=int, default=DEFAULTS.seed)
    p.add_argument(
        "--kill",
        action="append",
        default=[],
        metavar="UAV@T",
        help="kill UAV (1-based id) at time T seconds; repeatable",
    )
    add_fixed_options(p)


def config_from_args(args: argparse.Namespace) -> RunConfig:
    """Turn parsed options into a :class:`RunConfig` (validating what argparse cannot)."""
    name = args.scenario
    if name is None:
        name = args.topology if args.topology in ("swarmA", "swarmB") else DEFAULTS.scenario
    scenario = get_scenario(name)
    for warning in scenario_warnings(scenario):
        print(f"netsim: warning: {warning}", file=sys.stderr)
    return RunConfig(
        scenario=name,
        topology=args.topology,
        latency=args.latency,
        loss=args.loss,
        bitrate_bps=args.bitrate,
        protocol=args.protocol,
        seed=args.seed,
        kills=tuple(parse_kill(text, scenario) for text in args.kill),
        **fixed_options(args),
    )


def main(args: argparse.Namespace) -> int:
    config = config_from_args(args)
    if not args.no_record:
        config = dataclasses.replace(config, log_transmissions=True)
    result = run(config)
    document = result.to_json()
    record = None
    if not args.no_record:
        from netsim.recording import write_recording  # rerun only when recording

        record = Path(args.record) if args.record else default_recording_path(result)
        record.parent.mkdir(parents=True, exist_ok=True)
        write_recording(result, result.flight, record)
        document["recording"] = str(record)
    if args.export:
        export(result, document, Path(args.export))
    if args.json:
        print(json.dumps(document, indent=2, allow_nan=False))
        return 0
    print(summary(result, document))
    if args.export:
        print(f"exported to {args.export}/")
    if record is not None:
        print(f"recording: {record}  (open it with: netsim view {record})")
    return 0


def default_recording_path(result: RunResult) -> Path:
    """``runs/<scenario>_<protocol>_seed<N>.rrd``, the scenario name made file-safe."""
    stem = re.sub(r"[^A-Za-z0-9_.-]+", "-", result.scenario.name).strip("-")
    return Path("runs") / f"{stem}_{result.config.protocol}_seed{result.config.seed}.rrd"


def summary(result: RunResult, d: dict[str, Any]) -> str:
    """A short human summary of a run, from its JSON document ``d``."""
    s = result.scenario
    net, msg, ben = d["network"], d["messages"], d["benefit"]
    comps = len(net["components"])
    diameter = "disconnected" if net["diameter"] is None else f"diameter {net['diameter']}"
    lines = [
        f"scenario {s.name}: {s.n_uavs} UAVs, {s.n_targets} targets; protocol {d['protocol']}",
        f"network {d['channel']['topology']}: {net['nodes']} nodes, {net['edges']} edges, "
        f"{comps} component{'s' * (comps != 1)}, {diameter}",
        f"channel: latency {d['channel']['latency']}, loss {d['channel']['loss']}, "
        f"seed {d['seed']}",
    ]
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
    lines.append(
        f"messages: {msg['originated']} originated, {msg['transmissions']} transmissions, "
        f"{msg['receptions']} receptions, {msg['dropped']} dropped, {msg['bytes']} bytes "
        f"(largest frame {msg['max_frame_bytes']} B)"
    )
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
    lines.append(f"reference: {match} the perfect-information decision")
    lines.append(f"wall time: {result.wall_s:.2f} s (engagement, simulation, optimum, flight)")
    agreement = d["agreement"]
    if agreement["views"] > 1:
        knew = agreement["knew_disagreement"]
        lines.append(
            f"agreement: {agreement['views']} different views of the decision; "
            f"{knew} UAV{'s' * (knew != 1)} knew they disagreed with a neighbour"
        )
        for comp in agreement["per_component"] if comps > 1 else []:
            chosen = "; ".join(f"T{t}: {v}" for t, v in comp["assignment"].items()) or "nothing"
            lines.append(f"  component {comp['uavs']}: {chosen}")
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


def export(result: RunResult, document: dict[str, Any], directory: Path) -> None:
    """Write scenario.json, engagement.csv, decision.json and metrics.json into ``directory``."""
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise UserError(
            f"--export {directory}: cannot create the directory ({err.strerror})"
        ) from None
    scenario = dataclasses.asdict(result.scenario)
    _write_json(directory / "scenario.json", scenario)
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
