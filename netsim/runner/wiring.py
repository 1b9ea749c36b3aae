"""One run, wired together: scenario -> engagement -> agents on the network -> mission.

This is the ns-3 "helper" layer: it owns no model of its own. :func:`run` resolves the
scenario and the topology, has the swarm decide (:func:`decide`: one protocol agent per
UAV, built by :func:`build_agents`, run by :func:`netsim.swarm.simulation.simulate`),
flies the decision (:func:`netsim.swarm.mission.fly_mission`, which calls :func:`decide`
again for every restrike wave), and scores what the swarm decided against the exact
optimum and against the protocol's own perfect-information reference.

One ``numpy.random.Generator`` seeded with ``RunConfig.seed`` makes every random draw of
the run (random topologies first, then the channel), so the same config gives the same
result.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable

import networkx as nx
import numpy as np

from analysis.objective import evaluate
from analysis.optimum import optimal_assignment
from netsim.errors import UserError
from netsim.flight.engagement import Engagement, compute_engagement
from netsim.radio.topology import build_topology
from netsim.runner.checks import check_config, dcsdm_rules
from netsim.runner.config import PROTOCOLS, RunConfig, topology_spec
from netsim.runner.document import RunResult
from netsim.runner.report import partition_report
from netsim.swarm.mission import RestrikeRules, fly_mission
from netsim.swarm.mobility import (
    Cut,
    Jam,
    MovingLinks,
    SwarmMotion,
    jam_filter,
    parse_cut,
    parse_jam,
)
from netsim.swarm.simulation import simulate
from netsim.swarm.verdict import Decision, decided_assignment, judge
from protocol.base import Agent
from protocol.cbaa import CbaaAgent, CbaaConfig, filled_assignment, sequential_greedy, slot_targets
from protocol.dcsdm import DEFAULT_READING, solve_reference
from protocol.dcsdm_agent import DcsdmAgent, DcsdmConfig, Relay
from protocol.gossip import SharedRounds
from protocol.pacing import PacingConfig
from protocol.problem import AllocationProblem, Assignment
from scenarios.model import Scenario


def dcsdm_config(protocol: str, config: RunConfig) -> DcsdmConfig:
    """The DCSDM agent knobs of ``config`` for ``dcsdm`` or ``dcsdm-vector``."""
    rules = dcsdm_rules(protocol, config.dcsdm_reading)
    return DcsdmConfig(
        variant=rules.variant,
        reading=rules.reading,
        mtu_bytes=config.mtu_bytes,
        round_timeout_s=config.round_timeout_s,
        max_round_timeout_s=max(DcsdmConfig.max_round_timeout_s, config.round_timeout_s),
        resend_interval_s=config.resend_interval_s,
        relay=Relay(config.relay),
        pacing=pacing_config(config),
    )


def pacing_config(config: RunConfig) -> PacingConfig:
    """The agents' jitter and pacing for ``config``: active on a shared radio (a MAC)
    with the ``paced`` transport, inactive otherwise (``protocol.pacing``). Before they
    measure any, the agents assume the airtime of a frame of the MTU (under slotted
    ALOHA at least a slot)."""
    if config.mac == "none" or config.transport != "paced":
        return PacingConfig()
    channel = config.channel()
    assert channel.bitrate_bps is not None  # a shared medium needs one (ChannelConfig)
    airtime_s = 8.0 * config.mtu_bytes / channel.bitrate_bps
    if config.mac == "slotted-aloha":
        airtime_s = max(airtime_s, channel.slot_length_s)
    return PacingConfig(shared_medium=True, initial_airtime_s=airtime_s)


def build_agents(
    protocol: str,
    problem: AllocationProblem,
    config: RunConfig,
    gains: Callable[[int, float], np.ndarray] | None = None,
    rng: np.random.Generator | None = None,
) -> list[Agent]:
    """One agent per UAV for ``protocol`` (one of :data:`~netsim.runner.config.PROTOCOLS`).

    ``gains(k, t_s)`` is UAV k's gain row at time t (fresh information,
    :meth:`netsim.swarm.mobility.SwarmMotion.gain_row`); None: the rows of ``problem``.
    DCSDM reads it for every record it publishes; CBAA bids with the rows of its start
    whatever ``gains`` is (``protocol.cbaa``, "Scores are those of the auction's start").
    ``rng``: the decision's generator; when the agents jitter (:func:`pacing_config`),
    each gets a child of it (``Generator.spawn``, which draws nothing from ``rng``);
    required then.
    """
    pacing = pacing_config(config)
    if pacing.shared_medium and rng is None:
        raise ValueError("agents that jitter need the decision's random generator")
    rngs: list[np.random.Generator | None] = (
        list(rng.spawn(problem.n_uavs))
        if pacing.shared_medium and rng is not None
        else [None] * problem.n_uavs
    )

    def own(k: int) -> Callable[[float], np.ndarray] | None:
        return None if gains is None else functools.partial(gains, k)

    if protocol in ("dcsdm", "dcsdm-vector"):
        dcsdm = dcsdm_config(protocol, config)
        shared = SharedRounds()
        return [
            DcsdmAgent(k, problem, dcsdm, shared, own(k), rngs[k]) for k in range(problem.n_uavs)
        ]
    if protocol == "cbaa":
        cbaa = CbaaConfig(max_time_s=min(CbaaConfig.max_time_s, config.until_s), pacing=pacing)
        return [
            CbaaAgent(k, problem, cbaa, mtu_bytes=config.mtu_bytes, rng=rngs[k])
            for k in range(problem.n_uavs)
        ]
    raise UserError(f"unknown protocol {protocol!r} (choose from {', '.join(PROTOCOLS)})")


def reference_assignment(
    protocol: str, problem: AllocationProblem, reading: str = DEFAULT_READING
) -> Assignment:
    """What ``protocol`` decides with perfect information (its agents' target); DCSDM
    under the reading named ``reading``."""
    if protocol in ("dcsdm", "dcsdm-vector"):
        return solve_reference(problem, dcsdm_rules(protocol, reading)).assignment
    winners = sequential_greedy(problem)
    return filled_assignment(winners, slot_targets(problem.required), problem.n_uavs)


def decide(
    config: RunConfig,
    scenario: Scenario,
    engagement: Engagement,
    graph: nx.Graph,
    rng: np.random.Generator,
    kills: dict[int, float],
    cuts: tuple[Cut, ...],
    jams: tuple[Jam, ...],
) -> Decision:
    """Let the swarm of ``scenario`` decide over ``graph``, as ``config`` says.

    Parameters
    ----------
    config : the run's knobs (protocol, channel, mobility, time bound).
    scenario, engagement : the world at the decision's start and its gains.
    graph : the communication graph at the start (nodes are UAV indices).
    rng : the decision's random generator.
    kills, cuts, jams : UAV index -> kill time, link cuts and jammers, in seconds from the
        decision's start and by UAV index.

    Returns
    -------
    The :class:`~netsim.swarm.verdict.Decision`.
    """
    motion = SwarmMotion(scenario, engagement, fresh_information=not config.stale_information)
    links = MovingLinks(
        topology_spec(config, scenario),
        motion,
        {(min(a, b), max(a, b)) for a, b in graph.edges},
        static=config.static_topology,
        cuts=cuts,
    )
    gains = None if config.stale_information else motion.gain_row
    problem = engagement.problem
    radio = config.reception != "disk"
    agents = build_agents(config.protocol, problem, config, gains, rng)
    sim = simulate(
        agents,
        graph,
        config.channel(),
        rng,
        config.until_s,
        kills,
        log_transmissions=config.log_transmissions,
        links=links,
        jammed=jam_filter(jams, motion) if jams else None,
        # Committed teams fly only where their positions matter: moving links, jammers.
        decided=motion.decided if links.moving or jams or radio else None,
        positions=motion.positions_m if radio else None,
    )
    verdict = judge(problem, agents, sim)
    return Decision(motion, agents, sim, verdict, decided_assignment(agents, sim, verdict))


def run(config: RunConfig) -> RunResult:
    """Simulate one decision, fly it (restrikes included) and score both.

    Parameters
    ----------
    config : every knob of the run.

    Returns
    -------
    RunResult. Bad input raises :class:`~netsim.errors.UserError` (or a subclass) with one
    clear line.
    """
    start = time.perf_counter()
    scenario = check_config(config)
    engagement = compute_engagement(scenario)
    problem = engagement.problem
    rng = np.random.default_rng(config.seed)
    positions = np.array([u.position_m for u in scenario.uavs], dtype=float)
    graph = build_topology(topology_spec(config, scenario), positions, rng)
    index = {u.id: k for k, u in enumerate(scenario.uavs)}
    kills = {index[uav_id]: t_s for uav_id, t_s in config.kills}
    cuts = tuple(parse_cut(text, scenario) for text in config.cuts)
    jams = tuple(parse_jam(text) for text in config.jams)
    first = decide(config, scenario, engagement, graph, rng, kills, cuts, jams)
    sim, assignment = first.sim, first.assignment
    optimum = optimal_assignment(problem)
    lost = [k for k, alive in enumerate(sim.alive) if not alive and assignment[k] is None]
    evaluation = evaluate(problem, assignment, optimum.G, lost=lost)
    partition = partition_report(problem, assignment, first.agents, sim)
    reference = reference_assignment(config.protocol, problem, config.dcsdm_reading)
    mission = None
    if config.fly:
        mission = fly_mission(
            scenario,
            engagement,
            first,
            graph,
            topology_spec(config, scenario),
            config.static_topology,
            kills,
            cuts,
            jams,
            functools.partial(decide, config),
            RestrikeRules(enabled=config.restrike, detection_s=config.restrike_detection_s),
            seed=config.seed,
            planned=frozenset(j for j in reference if j is not None),
        )
    return RunResult(
        config=config,
        scenario=scenario,
        engagement=engagement,
        graph=graph,
        sim=sim,
        assignment=assignment,
        reference=reference,
        optimum=optimum,
        evaluation=evaluation,
        partition=partition,
        verdict=first.verdict,
        flight=None if mission is None else mission.flight,
        outcome=None if mission is None else mission.outcome,
        waves=() if mission is None else mission.waves,
        lives=() if mission is None else mission.lives,
        motion=first.motion,
        wall_s=time.perf_counter() - start,
    )
