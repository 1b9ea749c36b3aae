"""What delay costs the strike: the mobility study (docs/studies.md, "What delay costs the strike").

The swarm flies while it talks (``netsim.swarm.mobility``), so a slow decision is a strike that
starts late, from further on, over links that broke and gains that changed. This study
measures it on the mission as flown (``netsim.flight.outcome``), with mobility on and off.

Parts (each resumable: a finished run is never run again)
--------------------------------------------------------
1. **latency**: per-hop latency ``const:L`` for L in :data:`LATENCIES_S`, no loss;
2. **loss**: reception loss p in :data:`LOSSES` at :data:`LOSS_LATENCY` per hop;
3. **restrike**: :data:`KILLS` strikers shot down in flight (each of another team, half
   way between its commit and its team's planned arrival, in the first decision's
   timeline), restrike waves on and off.

Worlds: ``paper`` and ``random:50x15:SEED`` (a fresh world per seed), DCSDM, seeds
``0 .. seeds-1``. *Mobility on* is the default run (links follow the UAVs, gains are
fresh); *off* is ``--static-topology --stale-information``, the swarm of t = 0 (it still
flies straight until it commits: the flight always did). Parts 1-2 are sweeps
(:mod:`analysis.sweep`), in ``OUT/latency-on`` etc.; part 3 journals its runs in
``OUT/restrike.jsonl``.

Columns of the tidy tables (``latency.csv``, ``loss.csv``, ``restrike.csv``)
---------------------------------------------------------------------------
``world``, ``mobility`` (on/off), ``latency_s``, ``loss``, ``seed``, ``converged``,
``end_reason``, ``decision_time_s``, ``transmissions``, ``link_changes``, ``G_ratio``
(G / G* of the decision on the t = 0 plans), ``realised_G``, ``realised_ratio``
(realised G / G*: what the flown mission earned, per unit of the best plan of t = 0),
``targets_struck``, ``targets_lost``, ``mission_time_s``, ``converged_decision_time_s``
(the decision time of a converged run, empty otherwise: a run that did not converge has
no decision time, only its last decision change); part 3 adds ``kills``, ``restrike``
(on/off), ``waves``.

``summary.csv`` has per part, world, mobility and x value the mean of each measure with
its 95 % Student-t interval over the seeds; ``first_loss.csv`` the smallest latency at
which some seed lost a target, per world and mobility. ``mobility.png``/``.svg`` draw
parts 1-2, ``restrike.png``/``.svg`` part 3.

How the figures mark convergence: a point whose runs all converged is filled, one where
some did not is hollow, and one where none did is a cross, reached by a dotted line only
(the solid line joins the points where some run converged). The decision-time panel draws
the mean over converged runs; where none converged it draws the cross at the mean of the
runs' last decision changes, off the line: a time at which the UAVs stopped, each with a
decision of its own (at 1 s per hop every first round times out before anything
arrives, so each UAV decides alone, early, and the swarm over-strikes), not a faster
decision.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import math
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from analysis.compare import mean_interval
from analysis.parallel import journaled_tasks, open_executor
from analysis.sweep import SweepSpec, flatten, run_sweep
from netsim.runner import RunConfig, run

LATENCIES_S = (0.005, 0.02, 0.05, 0.1, 0.2, 0.35, 0.5, 0.7, 1.0)
"""Per-hop latencies of part 1, seconds: a short-range radio to a congested relay."""

LOSSES = (0.0, 0.2, 0.4, 0.6)
"""Loss probabilities of part 2."""

LOSS_LATENCY = "const:0.05"
"""Per-hop latency of part 2."""

KILLS = (1, 2, 3)
"""Strikers shot down in flight in part 3."""

WORLDS = ("paper", "random:50x15:{seed}")
"""The study's worlds (``{seed}``: a fresh random world per seed)."""

MOBILITY = {
    "on": {},
    "off": {"static_topology": True, "stale_information": True},
}
"""RunConfig fields of each mobility setting."""

MEASURES = (
    "decision_time_s",
    "transmissions",
    "link_changes",
    "G_ratio",
    "realised_G",
    "realised_ratio",
    "targets_struck",
    "targets_lost",
    "mission_time_s",
    "converged_decision_time_s",
)


def tidy(row: dict[str, Any]) -> dict[str, Any]:
    """The study's columns (module docstring) of a sweep row or a run document."""
    get = row.get
    g_opt = get("benefit.G_opt")
    realised = get("outcome.realised_G")
    return {
        "world": str(get("grid.scenario")).replace("{seed}", "SEED"),
        "latency_s": float(str(get("grid.latency")).split(":")[1]),
        "loss": get("grid.loss"),
        "seed": get("grid.seed"),
        "converged": get("converged"),
        "end_reason": get("end_reason"),
        "decision_time_s": get("decision_time_s"),
        "transmissions": get("messages.transmissions"),
        "link_changes": get("network.link_changes"),
        "G_ratio": get("benefit.ratio"),
        "realised_G": realised,
        "realised_ratio": None if not g_opt else realised / g_opt,
        "targets_struck": get("outcome.targets_struck"),
        "targets_lost": get("outcome.targets_lost"),
        "mission_time_s": get("outcome.mission_time_s"),
        "converged_decision_time_s": get("decision_time_s") if get("converged") else None,
    }


def _spec(part: str, mobility: str, seeds: int, worlds: Sequence[str] = WORLDS) -> SweepSpec:
    base = RunConfig(fly=True, **MOBILITY[mobility])
    common = {"scenario": tuple(worlds), "seed": tuple(range(seeds)), "base": base}
    if part == "latency":
        return SweepSpec(latency=tuple(f"const:{s:g}" for s in LATENCIES_S), loss=(0.0,), **common)
    return SweepSpec(latency=(LOSS_LATENCY,), loss=LOSSES, **common)


def sweep_parts(
    out: Path, seeds: int, executor: Any, progress: bool, worlds: Sequence[str] = WORLDS
) -> dict[str, list[dict]]:
    """Parts 1-2: four sweeps (part x mobility) over ``worlds``; returns their tidy rows
    per part."""
    tables: dict[str, list[dict]] = {"latency": [], "loss": []}
    for part in tables:
        for mobility in MOBILITY:
            spec = _spec(part, mobility, seeds, worlds)
            rows = run_sweep(spec, out / f"{part}-{mobility}", executor, progress)
            tables[part] += [{**tidy(r), "mobility": mobility} for r in rows]
    return tables


@dataclasses.dataclass(frozen=True)
class RestrikeTask:
    """One run of part 3: a world and seed, how many strikers die, restrikes on or off."""

    world: str
    seed: int
    kills: int
    restrike: bool

    def key(self) -> str:
        return json.dumps([self.world, self.seed, self.kills, self.restrike])


def victims(world: str, seed: int, count: int) -> tuple[tuple[int, float], ...]:
    """``count`` strikers of different teams, each killed half way between its commit and
    its team's planned arrival in the undisturbed mission: ((UAV id, time s), ...).

    Teams are taken by descending planned arrival (the late strikes leave a restrike the
    most time), one member each (the lowest id).
    """
    calm = run(RunConfig(scenario=world, seed=seed, restrike=False))
    flight = calm.flight
    teams = sorted(flight.targets.values(), key=lambda t: -t.arrival_time_s)
    chosen = []
    for team in teams[:count]:
        k = min(team.members)
        when = 0.5 * (flight.commit_time_s[k] + team.arrival_time_s)
        chosen.append((calm.problem.uav_ids[k], round(float(when), 3)))
    return tuple(chosen)


def run_restrike(task: RestrikeTask) -> dict[str, Any]:
    """One row of part 3 (module docstring)."""
    world = task.world.replace("{seed}", str(task.seed))
    kills = victims(world, task.seed, task.kills)
    config = RunConfig(scenario=world, seed=task.seed, kills=kills, restrike=task.restrike)
    result = run(config)
    row = flatten(result.to_json())
    row.update({"grid.scenario": task.world, "grid.latency": config.latency})
    row.update({"grid.loss": config.loss, "grid.seed": task.seed})
    return {
        **tidy(row),
        "mobility": "on",
        "kills": len(kills),
        "restrike": "on" if task.restrike else "off",
        "waves": len(result.waves),
        "key": task.key(),
    }


def restrike_part(
    out: Path, seeds: int, executor: Any, progress: bool, worlds: Sequence[str] = WORLDS
) -> list[dict]:
    """Part 3 over ``worlds``, journaled in ``OUT/restrike.jsonl`` (a finished task is never
    run again)."""
    tasks = [
        RestrikeTask(world, seed, kills, restrike)
        for world in worlds
        for kills in KILLS
        for seed in range(seeds)
        for restrike in (True, False)
    ]
    return journaled_tasks(
        run_restrike, tasks, executor, out / "restrike.jsonl", what="restrike", progress=progress
    )


def summarise(
    rows: Sequence[dict[str, Any]], group: Sequence[str], measures: Iterable[str] = MEASURES
) -> list[dict[str, Any]]:
    """Mean and 95 % interval of each measure over the seeds, per ``group`` columns."""
    cells: dict[tuple, list[dict]] = {}
    for row in rows:
        cells.setdefault(tuple(row[c] for c in group), []).append(row)
    out = []
    for key, members in cells.items():
        entry = dict(zip(group, key, strict=True))
        entry["runs"] = len(members)
        entry["converged"] = sum(bool(r["converged"]) for r in members)
        entry["converged_share"] = entry["converged"] / len(members)
        for m in measures:
            iv = mean_interval([None if r.get(m) is None else float(r[m]) for r in members])
            mean = math.nan if iv.mean is None else iv.mean
            low = mean if iv.low is None else iv.low
            high = mean if iv.high is None else iv.high
            entry.update({m: mean, f"{m}_low": low, f"{m}_high": high})
        out.append(entry)
    return out


def first_loss(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per world and mobility, the smallest latency at which some seed lost a target."""
    out = []
    for world in dict.fromkeys(r["world"] for r in rows):
        for mobility in MOBILITY:
            mine = [r for r in rows if r["world"] == world and r["mobility"] == mobility]
            lossy = sorted(r["latency_s"] for r in mine if (r["targets_lost"] or 0) > 0)
            out.append(
                {
                    "world": world,
                    "mobility": mobility,
                    "first_loss_latency_s": lossy[0] if lossy else None,
                    "seeds_losing_there": sum(
                        1
                        for r in mine
                        if lossy and r["latency_s"] == lossy[0] and (r["targets_lost"] or 0) > 0
                    ),
                    "seeds": len({r["seed"] for r in mine}),
                }
            )
    return out


def write_csv(path: Path, rows: Sequence[dict[str, Any]]) -> None:
    """A tidy table, columns in first-row order."""
    columns = list(dict.fromkeys(c for r in rows for c in r))
    with open(path, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=columns)
        writer.writeheader()
        writer.writerows(rows)


_PANELS = (
    ("realised_ratio", "realised G / G*"),
    ("targets_lost", "targets lost"),
    ("converged_share", "share of runs converged"),
    ("mission_time_s", "mission time (s)"),
    ("decision_time_s", "decision time (s)"),
)
_STYLE = {"on": ("tab:red", "o", "mobility on"), "off": ("tab:blue", "s", "mobility off")}
_COUNTS = ("targets_lost",)
"""Measures that count whole things: integer ticks (a mean over seeds may fall between)."""
_NON_NEGATIVE = ("targets_lost", "mission_time_s", "decision_time_s")
"""Measures that cannot be negative: their shaded intervals stop at 0 (with two or three
seeds a Student-t interval easily reaches below)."""
FIGURE_WIDTH_IN = 10.4
"""Both figures fit a page width of 1,600 px at their 150 dpi."""


def convergence_class(share: float) -> str:
    """How a point's marker shows its runs' convergence (module docstring).

    Parameters
    ----------
    share : the share of its runs that converged.

    Returns
    -------
    ``"all"`` (filled), ``"some"`` (hollow) or ``"none"`` (a cross).
    """
    return "all" if share >= 1.0 else "none" if share <= 0.0 else "some"


def _integer_axis(ax: Any) -> None:
    """Ticks at whole numbers only, and room for at least 0 and 1 (a count that is 0
    everywhere would otherwise be labelled at -0.04, -0.02, ...)."""
    from matplotlib.ticker import MaxNLocator

    low, high = ax.get_ylim()
    ax.set_ylim(min(low, -0.2), max(high, 1.2))
    ax.yaxis.set_major_locator(MaxNLocator(integer=True, min_n_ticks=1))


def _draw_line(ax: Any, cell: Sequence[dict[str, Any]], x_name: str, measure: str, style) -> None:
    """One mobility setting's points of one panel: line, interval and convergence marks."""
    colour, marker, name = style
    x = np.array([s[x_name] for s in cell], dtype=float)
    kind = [convergence_class(s["converged_share"]) for s in cell]
    # Decision time: converged runs only, and the cross off the line where none converged.
    shown = "converged_decision_time_s" if measure == "decision_time_s" else measure
    y = np.array([s[shown] for s in cell], dtype=float)
    none = np.array([c == "none" for c in kind])
    # Solid through the points where some run converged; dotted on to those where none
    # did (the decision-time crosses are another quantity, so no line reaches them).
    if shown == measure:
        ax.plot(x, y, color=colour, lw=1.0, ls=":")
    ax.plot(x, np.where(none, np.nan, y), color=colour, lw=1.5, label=name)
    if f"{shown}_low" in cell[0]:  # a share has no interval
        low = np.array([s[f"{shown}_low"] for s in cell], dtype=float)
        high = np.array([s[f"{shown}_high"] for s in cell], dtype=float)
        if measure in _NON_NEGATIVE:
            low = np.maximum(low, 0.0)
        ax.fill_between(x, low, high, color=colour, alpha=0.15, lw=0)
    for k in ("all", "some"):
        mask = np.array([c == k for c in kind])
        face = colour if k == "all" else "white"
        ax.plot(x[mask], y[mask], ls="", marker=marker, ms=4.5, mfc=face, mec=colour, mew=1.2)
        ax.lines[-1].set_gid(f"{name}/{k}")
    crosses = np.array([s[measure] for s in cell], dtype=float)[none]
    ax.plot(x[none], crosses, ls="", marker="X", ms=6, mfc=colour, mec="black", mew=0.6)
    ax.lines[-1].set_gid(f"{name}/none")


def mobility_figure(summary: Sequence[dict[str, Any]]) -> Any:
    """Parts 1-2: a column of panels per (part, world), a measure per row, both mobility
    settings as lines with their 95 % intervals (shaded) and their convergence marked
    (module docstring). Returns the figure."""
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.ticker import FuncFormatter, NullLocator

    from analysis.plots import plain_number

    columns = [
        (part, world)
        for part in ("latency", "loss")
        for world in dict.fromkeys(s["world"] for s in summary if s["part"] == part)
    ]
    figure = Figure(figsize=(FIGURE_WIDTH_IN, 1.9 * len(_PANELS) + 1.0), layout="constrained")
    axes = figure.subplots(len(_PANELS), len(columns), squeeze=False)
    for c, (part, world) in enumerate(columns):
        x_name = "latency_s" if part == "latency" else "loss"
        for r, (measure, label) in enumerate(_PANELS):
            ax = axes[r][c]
            for mobility, style in _STYLE.items():
                cell = sorted(
                    (
                        s
                        for s in summary
                        if s["part"] == part and s["world"] == world and s["mobility"] == mobility
                    ),
                    key=lambda s: s[x_name],
                )
                if part == "latency":
                    cell = [{**s, "latency_s": 1000 * s["latency_s"]} for s in cell]
                _draw_line(ax, cell, x_name, measure, style)
            if part == "latency":
                ax.set_xscale("log")
                ax.set_xticks([5, 20, 50, 200, 500, 1000])
                ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: plain_number(v)))
                ax.xaxis.set_minor_locator(NullLocator())
                ax.set_xlabel("per-hop latency (ms)", fontsize=8)
            else:
                ms = 1000 * float(LOSS_LATENCY.split(":")[1])
                ax.set_xlabel(f"loss probability ({ms:g} ms per hop)", fontsize=8)
            if measure in _COUNTS:
                _integer_axis(ax)
            ax.tick_params(labelsize=7)
            ax.set_ylabel(label, fontsize=8)
            if r == 0:
                ax.set_title(
                    f"{world}\n{'latency, no loss' if part == 'latency' else 'loss'}", fontsize=9
                )
            ax.grid(alpha=0.3)
    grey = {"color": "0.3", "ls": "", "mec": "0.3"}
    handles = [Line2D([], [], color=c, marker=m, label=n) for c, m, n in _STYLE.values()] + [
        Line2D([], [], marker="o", mfc="0.3", label="every run converged", **grey),
        Line2D([], [], marker="o", mfc="white", label="some runs did not converge", **grey),
        Line2D(
            [],
            [],
            marker="X",
            mfc="0.3",
            label="no run converged (decision time: the last decision change)",
            **grey,
        ),
    ]
    figure.legend(handles=handles, loc="outside lower center", ncols=3, fontsize=8)
    seeds = "/".join(str(n) for n in sorted({s["runs"] for s in summary}))
    figure.suptitle(f"{seeds} seeds per point, 95 % intervals of the mean shaded", fontsize=9)
    return figure


def restrike_figure(summary: Sequence[dict[str, Any]]) -> Any:
    """Part 3: realised G / G* and targets lost against the kills, restrikes on and off;
    a row of two panels per world. Returns the figure."""
    from matplotlib.figure import Figure

    worlds = list(dict.fromkeys(s["world"] for s in summary))
    panels = (("realised_ratio", "realised G / G*"), ("targets_lost", "targets lost"))
    figure = Figure(figsize=(FIGURE_WIDTH_IN * 0.7, 2.6 * len(worlds)), layout="constrained")
    axes = figure.subplots(len(worlds), len(panels), squeeze=False)
    style = {"on": ("tab:green", "restrike waves"), "off": ("tab:gray", "no restrike")}
    for row_axes, world in zip(axes, worlds, strict=True):
        for ax, (measure, label) in zip(row_axes, panels, strict=True):
            for restrike, (colour, name) in style.items():
                cell = sorted(
                    (s for s in summary if s["world"] == world and s["restrike"] == restrike),
                    key=lambda s: s["kills"],
                )
                x = np.array([s["kills"] for s in cell], dtype=float)
                y = np.array([s[measure] for s in cell], dtype=float)
                err = np.array(
                    [
                        [s[measure] - s[f"{measure}_low"] for s in cell],
                        [s[f"{measure}_high"] - s[measure] for s in cell],
                    ],
                    dtype=float,
                )
                ax.errorbar(
                    x, y, yerr=np.nan_to_num(err), color=colour, marker="o", capsize=3, label=name
                )
            ax.set_xticks(list(KILLS))
            if measure in _COUNTS:
                _integer_axis(ax)
            ax.set_xlabel("strikers shot down in flight", fontsize=9)
            ax.set_ylabel(label, fontsize=9)
            ax.set_title(world, fontsize=9)
            ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=8)
    seeds = "/".join(str(n) for n in sorted({s["runs"] for s in summary}))
    figure.suptitle(f"{seeds} seeds per point, 95 % intervals of the mean", fontsize=9)
    return figure


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m analysis.mobility [--out DIR] [--seeds N] [--workers W]``."""
    parser = argparse.ArgumentParser(
        prog="python -m analysis.mobility",
        description=__doc__,
        allow_abbrev=False,
    )
    parser.add_argument("--out", default="runs/mobility", help="output directory")
    parser.add_argument("--seeds", type=int, default=10, help="seeds per cell (default 10)")
    parser.add_argument("--workers", type=int, default=None, help="worker processes")
    parser.add_argument(
        "--worlds",
        default=",".join(WORLDS),
        help="worlds, comma-separated (default: %(default)s; one for a short run)",
    )
    args = parser.parse_args(argv)
    worlds = tuple(args.worlds.split(","))
    unknown = set(worlds) - set(WORLDS)
    if unknown:
        parser.error(f"--worlds: {', '.join(sorted(unknown))} not among {', '.join(WORLDS)}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    progress = sys.stderr.isatty()
    with open_executor(args.workers) as executor:
        tables = sweep_parts(out, args.seeds, executor, progress, worlds)
        strikes = restrike_part(out, args.seeds, executor, progress, worlds)
    summary = []
    for part, rows in tables.items():
        x_name = "latency_s" if part == "latency" else "loss"
        write_csv(out / f"{part}.csv", rows)
        summary += [{"part": part, **s} for s in summarise(rows, ("world", "mobility", x_name))]
    write_csv(out / "restrike.csv", strikes)
    restrike_summary = summarise(strikes, ("world", "kills", "restrike"))
    write_csv(out / "restrike_summary.csv", restrike_summary)
    write_csv(out / "summary.csv", summary)
    write_csv(out / "first_loss.csv", first_loss(tables["latency"]))
    for name, figure in (
        ("mobility", mobility_figure(summary)),
        ("restrike", restrike_figure(restrike_summary)),
    ):
        for suffix in ("png", "svg"):
            figure.savefig(out / f"{name}.{suffix}", dpi=150)
    for row in first_loss(tables["latency"]):
        print(row)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
