"""DCSDM and CBAA on a shared radio medium: the medium study (docs/studies.md, "A shared medium").

Every UAV of a random swarm shares one 802.11-style channel (``--mac csma``, 1 Mbit/s)
and hears its neighbours through the log-distance model with Rayleigh fading
(``--reception logdistance --fading rayleigh``); links are the model's mean range
(``--topology radio``). The study asks how decision time, collisions, bytes and the
share of runs that converge change with the swarm's size and its density, and where
each protocol's traffic saturates the channel.

The grid (each run journaled: an interrupted study loses nothing it finished)
-------------------------------------------------------------------------------
- protocol: ``dcsdm`` and ``cbaa``;
- size: ``random:NxN/10`` for N in :data:`SIZES` (a fresh world per seed);
- density: the radio range R in :data:`RANGES_M`, set through the transmit power
  (:func:`tx_power_for_range_dbm`); the random block holds one UAV per 20 m x 20 m, so
  a UAV has about pi R^2 / 400 neighbours, fewer at the block's edge (the measured mean
  degree is a column);
- seeds ``0 .. seeds-1``. Decision only (no flight): the medium is what is studied.

Columns of ``medium.csv`` (one row per run)
-------------------------------------------
``protocol``, ``n_uavs``, ``range_m``, ``seed``, ``mean_degree`` (at t = 0),
``converged``, ``end_reason``, ``decision_time_s``, ``transmissions``, ``bytes``,
``receptions`` (decoded), ``collisions``, ``faded``, ``collision_share``
(collisions / receptions that reached a live receiver: decoded, collided or faded),
``busy_share`` (mean share of the decision the medium was busy at a UAV),
``deferrals``, ``G_ratio`` (G / G* when the decision is valid) and ``wall_s``.

``medium_summary.csv``: per protocol, size and range, the share converged and the mean
of each measure with its 95 % Student-t interval. ``medium.png``/``.svg``: the measures
against the swarm's size, a line per protocol and range.

Run: ``python -m analysis.medium [--out DIR] [--seeds 5] [--workers 2] [--sizes 20,50,100,200]
[--cw-counting dcf|bianchi]`` (``--cw-counting bianchi`` repeats the earlier table of
docs/studies.md; 27 minutes on one worker at 5 seeds on today's defaults).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from analysis.mobility import summarise, write_csv
from analysis.parallel import journaled_tasks, open_executor
from analysis.sweep import flatten
from netsim.radio.channel import CW_COUNTINGS
from netsim.runner import RunConfig, run

SIZES = (20, 50, 100, 200)
"""Swarm sizes N of ``random:NxN/10``."""

RANGES_M = (50.0, 100.0, 200.0)
"""Radio ranges, metres: about 20, 80 and 300 neighbours in an unbounded block."""

PROTOCOLS = ("dcsdm", "cbaa")

BITRATE_BPS = 1e6
LATENCY = "const:0.0001"
"""Per-hop processing, 0.1 ms: on a shared medium the airtime and the MAC are the delay."""

UNTIL_S = 120.0
"""The time bound of a run, simulated seconds."""

MEASURES = (
    "mean_degree",
    "decision_time_s",
    "transmissions",
    "bytes",
    "collisions",
    "collision_share",
    "faded",
    "busy_share",
    "G_ratio",
    "wall_s",
)


def tx_power_for_range_dbm(range_m: float, config: RunConfig | None = None) -> float:
    """The transmit power (dBm) at which the log-distance model's mean range is ``range_m``
    with the other knobs of ``config`` (default: RunConfig's)."""
    c = config or RunConfig()
    return (
        10.0 * c.path_loss_exponent * math.log10(range_m)
        + c.reference_loss_db
        + c.noise_dbm
        + c.sinr_threshold_db
    )


@dataclasses.dataclass(frozen=True)
class MediumTask:
    """One run of the study: a protocol, a swarm size, a radio range, a seed, and how CSMA
    counts its backoff (``RunConfig.cw_counting``)."""

    protocol: str
    n_uavs: int
    range_m: float
    seed: int
    cw_counting: str = "dcf"

    def key(self) -> str:
        return json.dumps([self.protocol, self.n_uavs, self.range_m, self.seed, self.cw_counting])

    def config(self) -> RunConfig:
        """The run's configuration (module docstring)."""
        n = self.n_uavs
        return RunConfig(
            scenario=f"random:{n}x{max(1, n // 10)}:{self.seed}",
            topology="radio",
            protocol=self.protocol,
            seed=self.seed,
            latency=LATENCY,
            bitrate_bps=BITRATE_BPS,
            mac="csma",
            cw_counting=self.cw_counting,
            reception="logdistance",
            fading="rayleigh",
            tx_power_dbm=tx_power_for_range_dbm(self.range_m),
            until_s=UNTIL_S,
            fly=False,
        )


def run_task(task: MediumTask) -> dict[str, Any]:
    """One row of ``medium.csv`` (module docstring)."""
    start = time.perf_counter()
    result = run(task.config())
    wall_s = time.perf_counter() - start
    row = flatten(result.to_json())
    heard = row["messages.receptions"] + row["messages.collisions"] + row["messages.faded"]
    graph = result.graph
    return {
        "protocol": task.protocol,
        "n_uavs": task.n_uavs,
        "range_m": task.range_m,
        "seed": task.seed,
        "mean_degree": 2.0 * graph.number_of_edges() / graph.number_of_nodes(),
        "converged": row["converged"],
        "end_reason": row["end_reason"],
        "decision_time_s": row["decision_time_s"],
        "transmissions": row["messages.transmissions"],
        "bytes": row["messages.bytes"],
        "receptions": row["messages.receptions"],
        "collisions": row["messages.collisions"],
        "faded": row["messages.faded"],
        "collision_share": row["messages.collisions"] / heard if heard else 0.0,
        "busy_share": row["messages.busy_share"],
        "deferrals": row["messages.deferrals"],
        "G_ratio": row.get("benefit.ratio") if row["converged"] else None,
        "wall_s": wall_s,
        "key": task.key(),
    }


def tasks(
    seeds: int, sizes: Sequence[int] | None = None, cw_counting: str = "dcf"
) -> list[MediumTask]:
    """The grid over ``sizes`` (default :data:`SIZES`), small runs first (so the first
    rows come quickly)."""
    return [
        MediumTask(protocol, n, r, seed, cw_counting)
        for n in (SIZES if sizes is None else sizes)
        for r in RANGES_M
        for protocol in PROTOCOLS
        for seed in range(seeds)
    ]


def run_study(
    out: Path,
    seeds: int,
    executor: Any,
    progress: bool,
    sizes: Sequence[int] | None = None,
    cw_counting: str = "dcf",
) -> list[dict[str, Any]]:
    """Every run of the grid, journaled in ``OUT/medium.jsonl``; rows in grid order."""
    grid = tasks(seeds, sizes, cw_counting)
    return journaled_tasks(
        run_task, grid, executor, out / "medium.jsonl", what="medium", progress=progress
    )


_PANELS = (
    ("converged_share", "share of runs converged", False),
    ("decision_time_s", "decision time (s, simulated)", True),
    ("transmissions", "frames sent per run", True),
    ("bytes", "bytes sent per run (B)", True),
    ("collision_share", "share of heard receptions collided", False),
    ("busy_share", "share of time the medium is busy", False),
)
_COLOURS = {"dcsdm": "tab:red", "cbaa": "tab:blue"}
_DASHES = ("-", "--", ":")
FIGURE_WIDTH_IN = 9.9
"""1,485 px at 150 dpi: readable at a page width of 1,600 px."""


def log_floor(values: np.ndarray) -> float:
    """Where a log panel's clipped intervals end: half its smallest positive value.

    Parameters
    ----------
    values : the panel's means and interval ends (any sign, NaN allowed).

    Returns
    -------
    Half the smallest positive finite value (1 if there is none).
    """
    positive = values[np.isfinite(values) & (values > 0)]
    return 0.5 * float(positive.min()) if positive.size else 1.0


def medium_figure(summary: Sequence[dict[str, Any]]) -> Any:
    """A panel per measure against the swarm's size: a colour per protocol, a dash per
    radio range, 95 % intervals as error bars.

    The intervals are the summary's Student-t intervals of the mean. On a log axis an
    interval whose lower end is at or below zero (few seeds, one slow run: 200 UAVs at
    50 m once took 13.8 +- 20 s) is clipped at :func:`log_floor` and its end marked with a
    downward triangle (gid ``clipped``), rather than drawn to a value the axis cannot hold.
    Returns the figure.
    """
    from matplotlib.figure import Figure

    from analysis.plots import label_log_axis

    sizes = sorted({int(s["n_uavs"]) for s in summary})
    figure = Figure(figsize=(FIGURE_WIDTH_IN, 2.8 * 2 + 0.5), layout="constrained")
    axes = figure.subplots(2, 3).ravel()
    ranges = sorted({s["range_m"] for s in summary})
    for ax, (measure, label, log) in zip(axes, _PANELS, strict=True):
        lows = [s.get(f"{measure}_low", s[measure]) for s in summary]
        floor = log_floor(np.array([*lows, *(s[measure] for s in summary)], dtype=float))
        for protocol, colour in _COLOURS.items():
            for range_m, dash in zip(ranges, _DASHES, strict=False):
                cell = sorted(
                    (s for s in summary if s["protocol"] == protocol and s["range_m"] == range_m),
                    key=lambda s: s["n_uavs"],
                )
                if not cell:
                    continue
                x = np.array([s["n_uavs"] for s in cell], dtype=float)
                y = np.array([s[measure] for s in cell], dtype=float)
                err = None
                if f"{measure}_low" in cell[0]:
                    low = np.array([s[f"{measure}_low"] for s in cell], dtype=float)
                    high = np.array([s[f"{measure}_high"] for s in cell], dtype=float)
                    clipped = log & (low <= 0)
                    low = np.where(clipped, floor, low)
                    err = np.nan_to_num(np.array([y - low, high - y]))
                    if clipped.any():
                        ax.plot(x[clipped], low[clipped], ls="", marker="v", ms=5, color=colour)
                        ax.lines[-1].set_gid("clipped")
                ax.errorbar(
                    x,
                    y,
                    yerr=err,
                    color=colour,
                    ls=dash,
                    marker="o",
                    ms=3,
                    capsize=2,
                    label=f"{protocol}, R = {range_m:g} m",
                )
        ax.set_xscale("log")
        ax.set_xticks(sizes, [str(n) for n in sizes])
        ax.minorticks_off()
        if log:
            ax.set_yscale("log")
            label_log_axis(ax.yaxis)
        else:  # a share: the whole of [0, 1], so that panels and studies compare
            ax.set_ylim(-0.03, 1.03)
        ax.set_xlabel("swarm size N (UAVs)", fontsize=9)
        ax.set_title(label, fontsize=10)
        ax.grid(alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    # Long handles, or the dashes of R = 100 m hide behind the marker and read as solid.
    # Two columns: a protocol's three ranges one under the other.
    figure.legend(handles, labels, loc="outside lower center", ncol=2, fontsize=8, handlelength=4.5)
    seeds = "/".join(str(n) for n in sorted({s["runs"] for s in summary}))
    title = f"means of {seeds} seeds per point with their 95 % intervals"
    if any(line.get_gid() == "clipped" for ax in axes for line in ax.lines):
        title += "; a triangle: the interval reaches 0 or below (clipped on the log axis)"
    figure.suptitle(title, fontsize=9)
    return figure


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m analysis.medium [--out DIR] [--seeds N] [--workers W]``."""
    parser = argparse.ArgumentParser(
        prog="python -m analysis.medium",
        description=__doc__,
        allow_abbrev=False,
    )
    parser.add_argument("--out", default="runs/medium", help="output directory")
    parser.add_argument("--seeds", type=int, default=5, help="seeds per cell (default 5)")
    parser.add_argument("--workers", type=int, default=None, help="worker processes")
    parser.add_argument(
        "--cw-counting",
        choices=CW_COUNTINGS,
        default="dcf",
        help="CSMA's backoff counting (netsim run --cw-counting; default %(default)s)",
    )
    parser.add_argument(
        "--sizes",
        default=",".join(map(str, SIZES)),
        help="swarm sizes N, comma-separated (default: %(default)s; fewer for a short run)",
    )
    args = parser.parse_args(argv)
    if args.seeds < 1:
        parser.error("--seeds must be at least 1")
    try:
        sizes = tuple(int(n) for n in args.sizes.split(","))
    except ValueError:
        parser.error(f"--sizes must be whole numbers separated by commas, got {args.sizes!r}")
    if any(n < 1 for n in sizes):
        parser.error("--sizes must be at least 1")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with open_executor(args.workers) as executor:
        rows = run_study(out, args.seeds, executor, sys.stderr.isatty(), sizes, args.cw_counting)
    write_csv(out / "medium.csv", rows)
    summary = summarise(rows, ("protocol", "n_uavs", "range_m"), MEASURES)
    write_csv(out / "medium_summary.csv", summary)
    figure = medium_figure(summary)
    for suffix in ("png", "svg"):
        figure.savefig(out / f"medium.{suffix}", dpi=150)
    for s in summary:
        print(
            f"{s['protocol']:<6} N={s['n_uavs']:<4} R={s['range_m']:<5g} "
            f"degree {s['mean_degree']:6.1f}  converged {s['converged']}/{s['runs']}  "
            f"time {s['decision_time_s']:7.3f} s  frames {s['transmissions']:9.0f}  "
            f"collided {s['collision_share']:.2f}  busy {s['busy_share']:.2f}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
