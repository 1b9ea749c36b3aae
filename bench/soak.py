"""Soak: thousands of random runs, looking for the defects a simulator must not have.

Every configuration is drawn from one seeded generator: a random swarm (2-60 UAVs, 1-12
targets) of any built-in family (``random``, ``scarce``: more UAVs asked for than there
are; ``constrained``: many pairs infeasible), any topology, any latency model, loss up
to 1 (sometimes in bursts), a bitrate down to 57.6 kbit/s, an MTU of 252 or 1500 bytes,
0-3 UAVs killed during the decision, and one of the protocols; links that follow the
UAVs or stay as at t = 0, fresh or stale gains, sometimes a cut link or a jammer, DCSDM
relaying by every UAV or by a backbone (half each), a shared medium (ALOHA, slotted
ALOHA or CSMA) on some of the runs with a bitrate, reception against distance
(log-distance path loss, Rayleigh or Nakagami fading) on a quarter (on half of those
with a shared medium, carrier sense and interference out to 400 m), and one run in four
flown as a mission with one more UAV shot down in flight (restrike waves). Each run is
bounded by simulated time (``until_s``, 120 s): one that reaches it ends ``time_bound``,
an honest ending that is counted like the others. Here each run also has a wall-clock
bound (``--wall``), which catches a livelock that never lets simulated time reach its
bound; the slice in the tests has none, so a busy machine cannot fail it. A run is a
failure when it

* **hangs** (exceeds the wall bound) or **crashes** (raises anything);
* says **converged** while its decision breaks a structural constraint, or while a
  live UAV's decision is not its entry in the agreed view;
* has an **assignment that uses a dead UAV**: one killed before it committed;
* (a mission) flies a **broken mission**: a UAV that jumps between two samples (faster
  than v_max, between waves too), more restrike waves than kills, or a realised G that
  is not a number.

Anything else (disagreement under a partition, a time bound under total loss) is an
honest ending and is only counted. Every failure is kept as a one-line ``netsim
run`` reproducer in ``--failures`` (default ``bench/soak_failures.txt``).

The **connected class** (``--class connected``) asks more: every run's graph is
connected at t = 0 and keeps its links (``--static-topology``), loss is at most 0.3, no
UAV is killed, no link cut, nothing jammed; the medium is any of none, ALOHA, slotted
ALOHA and CSMA (at 1 Mbit/s or 250 kbit/s when shared), and ``until_s`` is 300 s. Where
nothing keeps the swarm apart, a DCSDM run (either variant) that ends in
**disagreement** or at the **time bound** is a failure too: an avoidable one.

Run: ``python bench/soak.py [--runs 2000] [--workers 2] [--seed 0] [--wall 120]
[--class all|connected]``.
A short slice of the same generator runs in CI (``tests/test_soak.py``), bounded by
simulated time alone.
"""

from __future__ import annotations

import argparse
import dataclasses
import multiprocessing
import signal
import sys
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import networkx as nx
import numpy as np

from analysis.objective import violations
from netsim.radio.topology import build_topology
from netsim.runner import RunConfig, run
from netsim.runner.checks import check_config
from netsim.runner.config import PROTOCOLS, topology_spec
from netsim.swarm.simulation import commit_times_s

TOPOLOGIES = ("default", "complete", "line", "ring", "grid", "er:0.3", "knn:3", "disk:45")
LATENCIES = ("const:0.005", "const:0.05", "uniform:0.001:0.02", "exp:0.01", "lognormal:0.01:0.5")
BITRATES = (None, None, 1e6, 250e3, 57.6e3)
FAMILIES = ("random", "scarce", "constrained")


@dataclass(frozen=True)
class Outcome:
    """One soak run: its config, how it ended, and what is wrong with it (empty: fine).

    ``end_s`` is the simulated time the decision stopped (``config.until_s`` when it
    reached its bound) and ``events`` the SimPy events it took; both are 0 for a run that
    hung or crashed. ``wall_s`` is the only field that depends on the machine.
    """

    config: RunConfig
    end_reason: str
    failure: str
    detail: str
    wall_s: float
    end_s: float = 0.0
    events: int = 0


def draw_config(rng: np.random.Generator) -> RunConfig:
    """One random configuration (module docstring)."""
    n_uavs = int(rng.integers(2, 61))
    n_targets = int(rng.integers(1, 13))
    scenario = f"random:{n_uavs}x{n_targets}:{int(rng.integers(0, 10**6))}"
    topology = TOPOLOGIES[int(rng.integers(len(TOPOLOGIES)))]
    loss = float(rng.choice([0.0, 0.0, 1.0, round(float(rng.uniform(0.0, 1.0)), 3)]))
    burst = None
    if rng.random() < 0.15:
        burst = (
            f"ge:{rng.uniform(0.01, 0.2):.3f}:{rng.uniform(0.1, 0.5):.3f}:{rng.uniform(0.5, 1):.3f}"
        )
        loss = min(loss, 0.2)
    kills = []
    count = min(n_uavs, int(rng.integers(0, 4)))  # drawn first: the stream stays the same
    for uav in rng.choice(np.arange(1, n_uavs + 1), size=count, replace=False):
        kills.append((int(uav), round(float(rng.uniform(0.0, 1.0)), 3)))
    latency = LATENCIES[int(rng.integers(len(LATENCIES)))]
    bitrate_bps = BITRATES[int(rng.integers(len(BITRATES)))]
    mtu_bytes = int(rng.choice([252, 1500]))
    protocol = PROTOCOLS[int(rng.integers(len(PROTOCOLS)))]
    seed = int(rng.integers(0, 2**31))
    # Taken from the run seed, not drawn: the stream stays that of the random-only soak.
    family = FAMILIES[seed % len(FAMILIES)]
    mission = (seed >> 4) % 4 == 0
    if mission:
        victim = 1 + (seed >> 6) % n_uavs
        if victim not in {uav for uav, _ in kills}:
            kills.append((victim, 2.0 + (seed >> 8) % 7))
    # A shared medium needs a bitrate (and reads latency as propagation): half of those runs.
    mac = ("none", "csma", "none", "aloha", "slotted-aloha")[(seed >> 11) % 5]
    mac = mac if bitrate_bps is not None else "none"
    reception = "logdistance" if (seed >> 13) % 4 == 0 else "disk"
    fading = ("none", "rayleigh", "nakagami:2")[(seed >> 15) % 3] if reception != "disk" else "none"
    # Half of the shared, log-distance runs sense (and are jammed by) UAVs out to 400 m,
    # beyond the 255 m range their links reach.
    sensing = mac != "none" and reception != "disk" and (seed >> 17) % 2 == 0
    cuts = (f"1-2@{0.01 * ((seed >> 9) % 10):g}:0.4",) if n_uavs > 1 and seed % 7 == 0 else ()
    jams = ("0,0,30@0:0.3",) if seed % 11 == 0 else ()
    relay = "backbone" if protocol != "cbaa" and (seed >> 19) % 2 == 0 else "all"
    return RunConfig(
        scenario=scenario.replace("random", family, 1),
        topology=None if topology == "default" else topology,
        latency=latency,
        loss=loss,
        burst=burst,
        bitrate_bps=bitrate_bps,
        mtu_bytes=mtu_bytes,
        protocol=protocol,
        seed=seed,
        until_s=120.0,
        kills=tuple(sorted(kills)),
        fly=mission,
        static_topology=bool((seed >> 2) % 2),
        stale_information=bool((seed >> 3) % 2),
        cuts=cuts,
        jams=jams,
        mac=mac,
        reception=reception,
        fading=fading,
        sensing_range_m=400.0 if sensing else None,
        relay=relay,
    )


CLASSES = ("all", "connected")
"""The soak's classes (module docstring)."""
SHARED_MACS = ("aloha", "slotted-aloha", "csma")
CONNECTED_LOSSES = (0.0, 0.0, 0.05, 0.1, 0.2, 0.3)
CONNECTED_UNTIL_S = 300.0


def connected_at_start(config: RunConfig) -> bool:
    """Is the run's communication graph connected at t = 0 (the graph ``run`` builds)?"""
    scenario = check_config(config)
    positions = np.array([u.position_m for u in scenario.uavs], dtype=float)
    graph = build_topology(
        topology_spec(config, scenario), positions, np.random.default_rng(config.seed)
    )
    return nx.is_connected(graph)


def draw_connected_config(rng: np.random.Generator) -> RunConfig:
    """One configuration of the connected class (module docstring): a draw of the whole
    soak narrowed to it, drawn again until its graph is connected."""
    while True:
        config = draw_config(rng)
        mac = ("none", *SHARED_MACS)[int(rng.integers(4))]
        bitrate_bps = config.bitrate_bps
        if mac != "none":
            bitrate_bps = (1e6, 250e3)[int(rng.integers(2))]
        config = dataclasses.replace(
            config,
            loss=float(rng.choice(CONNECTED_LOSSES)),
            burst=None,
            kills=(),
            cuts=(),
            jams=(),
            fly=False,
            static_topology=True,
            mac=mac,
            bitrate_bps=bitrate_bps,
            reception="disk",
            fading="none",
            sensing_range_m=None,
            until_s=CONNECTED_UNTIL_S,
        )
        if connected_at_start(config):
            return config


def draw_configs(n: int, seed: int, kind: str = "all") -> list[RunConfig]:
    """The first ``n`` configurations of the soak of class ``kind`` seeded with ``seed``."""
    rng = np.random.default_rng(seed)
    draw = draw_connected_config if kind == "connected" else draw_config
    return [draw(rng) for _ in range(n)]


def avoidable(outcome: Outcome) -> Outcome:
    """In the connected class, a DCSDM run that did not converge failed (module docstring)."""
    if outcome.failure or outcome.config.protocol == "cbaa":
        return outcome
    if outcome.end_reason in ("disagreement", "time_bound"):
        return dataclasses.replace(outcome, failure=f"avoidable-{outcome.end_reason}")
    return outcome


def reproducer(config: RunConfig) -> str:
    """The ``netsim run`` command line that repeats ``config``."""
    argv = ["netsim", "run", "--scenario", config.scenario]
    if config.topology:
        argv += ["--topology", config.topology]
    argv += ["--protocol", config.protocol, "--latency", config.latency, "--loss", str(config.loss)]
    if config.burst:
        argv += ["--burst", config.burst]
    if config.bitrate_bps is not None:
        argv += ["--bitrate", f"{config.bitrate_bps:g}"]
    argv += ["--mtu", str(config.mtu_bytes), "--seed", str(config.seed)]
    argv += ["--until", f"{config.until_s:g}"]
    for uav, t_s in config.kills:
        argv += ["--kill", f"{uav}@{t_s:g}"]
    argv += ["--mac", config.mac] if config.mac != "none" else []
    argv += ["--reception", config.reception] if config.reception != "disk" else []
    argv += ["--fading", config.fading] if config.fading != "none" else []
    if config.sensing_range_m is not None:
        argv += ["--sensing-range", f"{config.sensing_range_m:g}"]
    argv += ["--static-topology"] if config.static_topology else []
    argv += ["--stale-information"] if config.stale_information else []
    argv += ["--relay", config.relay] if config.relay != "all" else []
    argv += ["--transport", config.transport] if config.transport != "paced" else []
    for cut in config.cuts:
        argv += ["--cut", cut]
    for jam in config.jams:
        argv += ["--jam", jam]
    return " ".join([*argv, "--no-record"])


class _WallBound(Exception):
    pass


def _alarm(signum, frame):  # pragma: no cover - only on a hang
    raise _WallBound


def soak_one(config: RunConfig, wall_s: float | None = None) -> Outcome:
    """Run ``config`` and classify it (module docstring).

    Parameters
    ----------
    config : the run; its ``until_s`` bounds it in simulated time.
    wall_s : a wall-clock bound as well, seconds (a run over it is a ``hang``); None (the
        tests) for none, so that how busy the machine is cannot change the outcome.

    Returns
    -------
    The :class:`Outcome`; ``failure`` is empty for an honest ending, ``time_bound``
    included.
    """
    start = time.perf_counter()
    if wall_s is not None:
        signal.signal(signal.SIGALRM, _alarm)
        signal.setitimer(signal.ITIMER_REAL, wall_s)
    try:
        result = run(config)
    except _WallBound:
        return Outcome(config, "-", "hang", f"over {wall_s:g} s", time.perf_counter() - start)
    except Exception as err:
        detail = f"{type(err).__name__}: {err}"
        return Outcome(config, "-", "crash", detail, time.perf_counter() - start)
    finally:
        if wall_s is not None:
            signal.setitimer(signal.ITIMER_REAL, 0)
    wall = time.perf_counter() - start
    problem, sim = result.problem, result.sim

    def outcome(failure: str = "", detail: str = "") -> Outcome:
        return Outcome(
            config, result.end_reason, failure, detail, wall, sim.end_s, sim.simpy_events
        )

    commit = commit_times_s(sim)
    kill_at = dict(config.kills)
    for k, j in enumerate(result.assignment):
        uid = problem.uav_ids[k]
        if j is not None and not sim.alive[k] and (commit[k] is None or commit[k] > kill_at[uid]):
            return outcome("dead-uav", f"UAV {uid}")
    if result.converged:
        broken = violations(problem, result.assignment, priority=False)
        if broken:
            return outcome("converged-but-invalid", broken[0])
    if result.flight is not None:
        broken_mission = mission_problem(result)
        if broken_mission:
            return outcome("broken-mission", broken_mission)
    return outcome()


def mission_problem(result) -> str:
    """What is wrong with a flown mission (module docstring), "" if nothing."""
    flight = result.flight
    xyz = np.stack((flight.x_m, flight.y_m, flight.z_m))
    step = np.linalg.norm(np.diff(xyz, axis=2), axis=0)
    dt = float(flight.t_s[1] - flight.t_s[0]) if flight.t_s.size > 1 else 1.0
    fastest = float(np.nanmax(step, initial=0.0)) / dt
    if fastest > result.scenario.limits.v_max_mps + 1e-6:
        return f"a UAV moved at {fastest:.1f} m/s between two samples"
    if len(result.waves) > len(result.config.kills):
        return f"{len(result.waves)} restrike waves for {len(result.config.kills)} kills"
    if not np.isfinite(result.outcome.realised_G):
        return "realised G is not a number"
    return ""


def _soak_task(args: tuple[RunConfig, float | None]) -> Outcome:
    return soak_one(*args)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    parser.add_argument("--runs", type=int, default=2000)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    # 120 s: a broadcast storm under pure ALOHA on a complete graph of 50+ UAVs (every frame
    # collides, so DCSDM repeats itself until --until) takes up to ~85 s and still ends.
    parser.add_argument("--wall", type=float, default=120.0, help="wall bound per run, s")
    parser.add_argument(
        "--failures", type=Path, default=Path(__file__).with_name("soak_failures.txt")
    )
    parser.add_argument("--class", dest="kind", choices=CLASSES, default="all")
    args = parser.parse_args()

    configs = draw_configs(args.runs, args.seed, args.kind)
    outcomes: list[Outcome] = []
    start = time.perf_counter()
    with multiprocessing.Pool(args.workers, maxtasksperchild=50) as pool:
        for i, outcome in enumerate(
            pool.imap_unordered(_soak_task, [(c, args.wall) for c in configs]), 1
        ):
            if args.kind == "connected":
                outcome = avoidable(outcome)
            outcomes.append(outcome)
            if outcome.failure:
                print(f"  {outcome.failure}: {outcome.detail}\n    {reproducer(outcome.config)}")
            if i % 100 == 0 or i == len(configs):
                print(
                    f"{i}/{len(configs)} runs, {time.perf_counter() - start:.0f} s", file=sys.stderr
                )

    table = Counter((o.config.protocol, o.end_reason) for o in outcomes)
    failures = Counter(o.failure for o in outcomes if o.failure)
    print(
        f"\nsoak: {len(outcomes)} runs (class {args.kind}, seed {args.seed}), "
        f"{time.perf_counter() - start:.0f} s wall"
    )
    print(f"{'protocol':<14} {'end_reason':<18} runs")
    for (protocol, reason), n in sorted(table.items()):
        print(f"{protocol:<14} {reason:<18} {n}")
    walls = np.array([o.wall_s for o in outcomes])
    print(f"wall per run: median {np.median(walls):.2f} s, max {walls.max():.1f} s")
    events = max(o.events for o in outcomes)
    bounded = sum(o.end_reason == "time_bound" for o in outcomes)
    print(f"most SimPy events in a run: {events}; runs at the simulated bound: {bounded}")
    missions = [o for o in outcomes if o.config.fly]
    print(f"missions flown: {len(missions)}")
    kinds = ["hang", "crash", "converged-but-invalid", "dead-uav", "broken-mission"]
    if args.kind == "connected":
        kinds += ["avoidable-disagreement", "avoidable-time_bound"]
    for kind in kinds:
        print(f"{kind}: {failures.get(kind, 0)}")
    lines = [f"{o.failure}\t{o.detail}\t{reproducer(o.config)}" for o in outcomes if o.failure]
    args.failures.write_text("".join(line + "\n" for line in lines))
    print(f"reproducers: {args.failures} ({len(lines)})")
    return 1 if lines else 0


if __name__ == "__main__":
    sys.exit(main())
