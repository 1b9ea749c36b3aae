"""The knobs of a DCSDM agent (:class:`DcsdmConfig`), their bounds, and the time within
which an agent so configured is finished (:func:`decision_bound_s`)."""

from __future__ import annotations

from dataclasses import dataclass, field

from protocol.base import MIN_MTU_BYTES
from protocol.dcsdm import round_bound
from protocol.pacing import PacingConfig
from protocol.readings import Reading, Rules, Variant
from protocol.relay import Relay

MIN_TIMER_S = 1e-3
"""Lower bound of every DCSDM timer option, seconds: below it a timer is a busy loop."""


@dataclass(frozen=True)
class DcsdmConfig:
    """Knobs of the DCSDM agent (times in seconds of simulated time).

    variant : ``paper`` (default) or ``vector`` (``protocol.dcsdm.Variant``).
    max_rejoins : readmissions per UAV after being found absent. Default 2.
    reading : how the rules read the paper's open points (``protocol.dcsdm.Reading``).
    mtu_bytes : largest frame the agent builds. Default 1500 (an IP MTU, what the
        Wi-Fi and mesh radios of UAV swarms carry); >= 64.
    round_timeout_s : the shortest round timeout. Default 1.0.
    timeout_multiple : the timeout is at least this multiple of the longest round
        the agent has seen complete. A round's last record can leave up to
        one network crossing after this agent entered the round (the speaker entered
        late) and take another crossing to arrive, the longest round seen is about one
        crossing, and latency has tails. Default 4.0.
    max_round_timeout_s : the longest round timeout. Default 60.0: on a shared radio
        each hop can cost a second of jitter and a lost frame a few seconds of repair,
        so on the soak's 57-UAV ring under slotted ALOHA the first round took 29 s, and a
        round timed out sooner leaves live speakers out (``bench/soak.py --class connected``). The
        timeout reaches it only on a network that showed itself that slow.
    patience_s : the longest a round is extended, from its start, on evidence that its
        missing speakers spoke, and the longest gap between the lineages a finished
        agent repeats to a straggler. Default 10.0; at most ``max_round_timeout_s``.
    resend_interval_s : the first retransmission timeout, before any round trip is
        measured. Default 0.05 (a radio hop is milliseconds, not the Internet's second;
        the first sample arrives one round trip after the first record is sent).
    min_rto_s, max_rto_s : bounds of the retransmission timeout. Defaults 0.01, 2.0;
        the timeout is also kept below an eighth of the current round timeout (and of
        ``patience_s``), so a stuck round is asked about several times before it gives up.
    forward_delay_s : coalescing delay before forwarding new records. Default 0.002.
    relay : ``all`` (default: every agent forwards) or ``backbone`` (only the relays of
        the coverage condition do; module docstring, "Who relays").
    neighbour_window_s : with ``backbone``, a UAV heard within this time (or within four
        retransmission timeouts, if longer) is a neighbour. Default 0.5: UAVs speak
        every round (tens of milliseconds), and at the model's 10 m/s two UAVs move at
        most 10 m apart in that time.
    pacing : jitter and pacing on a shared radio (``protocol.pacing``; module docstring,
        "When it sends"). Default: a radio of its own, nothing delayed.

    Every timer but ``forward_delay_s`` (which may be 0) must be at least
    :data:`MIN_TIMER_S`.
    """

    variant: Variant = Variant.PAPER
    max_rejoins: int = 2
    reading: Reading = field(default_factory=Reading)
    mtu_bytes: int = 1500
    round_timeout_s: float = 1.0
    timeout_multiple: float = 4.0
    max_round_timeout_s: float = 60.0
    patience_s: float = 10.0
    resend_interval_s: float = 0.05
    min_rto_s: float = 0.01
    max_rto_s: float = 2.0
    forward_delay_s: float = 0.002
    relay: Relay = Relay.ALL
    neighbour_window_s: float = 0.5
    pacing: PacingConfig = field(default_factory=PacingConfig)

    def __post_init__(self) -> None:
        object.__setattr__(self, "variant", Variant(self.variant))
        object.__setattr__(self, "relay", Relay(self.relay))
        timers = ("round_timeout_s", "resend_interval_s", "min_rto_s", "max_rto_s", "patience_s")
        for name in (*timers, "neighbour_window_s"):
            value = getattr(self, name)
            if not (value >= MIN_TIMER_S and value < float("inf")):
                raise ValueError(f"{name} must be a finite time >= {MIN_TIMER_S} s, got {value}")
        if not 0.0 <= self.forward_delay_s < float("inf"):
            raise ValueError(f"forward_delay_s must be >= 0, got {self.forward_delay_s}")
        if not self.timeout_multiple >= 0.0:
            raise ValueError(f"timeout_multiple must be >= 0, got {self.timeout_multiple}")
        if not self.max_round_timeout_s >= self.round_timeout_s:
            raise ValueError(
                f"max_round_timeout_s ({self.max_round_timeout_s}) must be >= "
                f"round_timeout_s ({self.round_timeout_s})"
            )
        if not self.patience_s <= self.max_round_timeout_s:
            raise ValueError(
                f"patience_s ({self.patience_s}) must be <= "
                f"max_round_timeout_s ({self.max_round_timeout_s})"
            )
        if not self.max_rto_s >= self.min_rto_s:
            raise ValueError(f"max_rto_s must be >= min_rto_s, got {self.max_rto_s}")
        if not (isinstance(self.mtu_bytes, int) and self.mtu_bytes >= MIN_MTU_BYTES):
            raise ValueError(
                f"mtu_bytes must be an integer >= {MIN_MTU_BYTES}, got {self.mtu_bytes}"
            )
        Rules(self.variant, self.max_rejoins, self.reading)  # validates them

    @property
    def rules(self) -> Rules:
        """The public state machine's parameters."""
        return Rules(self.variant, self.max_rejoins, self.reading)


def decision_bound_s(n_uavs: int, n_targets: int, config: DcsdmConfig) -> float:
    """Simulated time within which every agent is finished (``protocol.dcsdm_agent``'s docstring,
    "Rounds, timeouts, absence")."""
    return round_bound(n_uavs, n_targets, config.rules) * (n_uavs + 2) * config.max_round_timeout_s
