"""The radio channel: what one hop costs in time and how often it fails.

Every knob lives in one frozen :class:`ChannelConfig`; the network layer
(``netsim.radio.network``) turns it into per-run random processes. The paper gives no
channel at all (its section 1 only motivates that communication load costs time),
so the whole model below is ours.

One hop, from a node deciding to transmit until a neighbour holds the message::

    processing_s  ->  wait for the node's own transmitter  ->  airtime  ->  latency
    (per hop)         (only with a finite bitrate)             8*size/bitrate   (random)

- **Latency** (``latency``): medium access plus propagation. By default it is drawn
  once per frame and shared by every neighbour that hears it: a broadcast is one
  emission, the random part (channel access, backoff) happens at the sender, and
  propagation differences over a swarm's few kilometres are microseconds. With
  ``latency_per_link=True`` it is drawn independently for every reception instead,
  so the neighbours of one broadcast hear it at different times (a model of
  per-link effects; it costs one simulator event per reception instead of one per
  frame). Specs are ``MODEL:PARAMS`` in seconds:

  ``const:S``                 every hop takes exactly S (S >= 0).
  ``uniform:LO:HI``           uniform on [LO, HI] (0 <= LO <= HI).
  ``exp:MEAN``                exponential with mean MEAN (> 0).
  ``lognormal:MEDIAN:SIGMA``  MEDIAN * exp(SIGMA * Z), Z standard normal: MEDIAN (> 0)
                              is the median in seconds, SIGMA (>= 0) the standard
                              deviation of the log-latency; mean = MEDIAN*exp(SIGMA^2/2).
- **Processing** (``processing_s``): a fixed per-hop forwarding delay at the
  transmitting node, origin included, so a message h hops away has paid it h times.
- **Bitrate** (``bitrate_bps``, None = infinite): a node has one transmitter; its
  transmissions go on the air one after another, each for ``8 * size_bytes /
  bitrate_bps`` seconds, and a reception completes when the whole frame has been
  sent (store and forward). Load therefore becomes queueing delay. Receivers are not
  a shared medium: there is no contention or collision between different nodes.
- **Loss** (``loss``): each reception is lost independently with this probability.
  With ``burst`` set (Gilbert-Elliott), each *directed* link (sender, receiver) has
  its own two-state Markov chain, advanced once per reception attempt on that link
  (packet-indexed, not time-indexed): from Good it turns Bad with P_GB, from Bad it
  recovers with P_BG; then the reception is lost with probability ``loss`` in Good
  and ``LOSS_BAD`` in Bad. Chains start in their stationary distribution, so the
  average loss is ``GilbertElliott.mean_loss(loss)`` from the first frame on.
- **Frame size** (``mtu_bytes``, default 1500): the largest frame a radio carries.
  1500 bytes is the IP MTU of the Wi-Fi and mesh radios UAV swarms fly with; a
  SiK-class telemetry radio (57.6 kbit/s) carries about 250 (``--mtu 252``). The
  network refuses a larger frame (a protocol that sends one has a bug); protocols
  are told the MTU and split what they send.
- **Relaying** (``ttl``, ``routing``): ``ttl`` is the hop limit of a flood whose
  Transmit has ``hops=None``; ``routing`` says how unicasts travel: ``"flood"``
  (flooded, only the destination delivers) or ``"shortest"`` (hop by hop along a
  shortest path of the static graph).

- **Medium access** (``mac``, default ``"none"``): with ``"none"`` every UAV owns a
  collision-free transmitter (the model above). ``"aloha"``, ``"slotted-aloha"`` and
  ``"csma"`` make the radio a shared medium (:mod:`netsim.radio.mac`): transmissions that
  overlap at a receiver collide there (hidden terminals included), a UAV cannot receive
  while it transmits, and the MAC decides when a frame goes on the air. They need a
  finite ``bitrate_bps`` (a frame that takes no time cannot collide), and ``latency``
  then stands for propagation and processing only: the MAC models the access itself.
  ``slot_s`` is slotted ALOHA's slot (default: the airtime of an MTU frame) and CSMA's
  backoff slot (default 20 us, 802.11b); ``difs_s`` (default 50 us) and ``cw_slots``
  (default 32: backoff of 0-31 slots, 802.11's CWmin) are CSMA's. ``cw_counting`` says
  how a backoff counts down (:mod:`netsim.radio.mac`): ``"dcf"`` (default), plain 802.11 DCF,
  one slot per idle slot after DIFS, and a frame that arrives to an idle medium goes
  DIFS later; ``"bianchi"``, the busy stretch counts one slot (Bianchi's model, and
  EDCA's rule), and such a frame goes at once. Broadcasts are not
  acknowledged, so their window stays at ``cw_slots``. A link-layer unicast (a hop of
  ``routing="shortest"``) is, as in 802.11 DCF: ``sifs_s`` (default 10 us) after its
  receiver has decoded it, the receiver sends an ACK of ``ack_bytes`` (default 14, at
  the channel's bitrate); a sender that has not decoded the ACK by its timeout doubles
  its window, up to ``cw_max_slots`` (default 1024), and sends the frame again, at most
  ``retry_limit`` times (default 7, 802.11's short retry limit) before it gives it up.
  Carrier sense and interference reach the graph neighbours, or with ``sensing_range_m``
  (metres; needs ``reception="logdistance"``) every UAV within that distance of the
  sender as well: a transmission then occupies, and interferes at, UAVs it cannot be
  decoded by (802.11 senses energy well below the level it decodes).

- **Reception** (``reception``, default ``"disk"``): a graph neighbour hears a frame unless
  the loss draw says otherwise. ``"logdistance"`` adds log-distance path loss, fading and an
  SINR threshold (:mod:`netsim.radio.reception`; ``tx_power_dbm`` 20, ``reference_loss_db`` 40 at
  1 m, ``path_loss_exponent`` 2.7, ``noise_dbm`` -95, ``sinr_threshold_db`` 10, ``fading``
  ``none`` / ``rayleigh`` / ``nakagami:M``), and the topology ``radio`` is the unit disk of
  its range (:attr:`ChannelConfig.radio_range_m`). On a shared medium a receiver decodes one
  frame at a time. ``capture`` is the disk model's rule for overlapping receptions:
  ``"first"`` (default) the receiver keeps the frame it locked on first (802.11's preamble
  lock) and loses those that reach it meanwhile, ``"none"`` all overlapping receptions are
  lost. The log-distance model has its own rule, by SINR (:mod:`netsim.radio.mac`), and takes
  only the default.

Without a shared medium there is no link-layer retransmission, and with one only a
unicast is retried (above): a lost broadcast reception is gone, and protocols that must
survive loss re-broadcast on their own timers.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np

from netsim.errors import UserError
from protocol.base import MIN_MTU_BYTES

Routing = Literal["flood", "shortest"]
ROUTINGS: tuple[str, ...] = ("flood", "shortest")
# Upper bounds of the channel's counts, each with its reason (a count beyond them is a
# typo, and some would cost memory or time without bound).
MAX_TTL = 5000
"""Hops: a flood never needs more hops than the largest swarm has UAVs (5000)."""
MAX_MTU_BYTES = 65535
"""Bytes: the largest IP datagram; no radio link carries a larger frame."""
MAX_CW_SLOTS = 2**20
"""CSMA window, slots: 802.11 stops at 1023; 2^20 slots of 20 us is 21 s of backoff."""
MAX_RETRY_LIMIT = 255
"""CSMA retransmissions: 802.11's retry counters are 8-bit."""
MACS: tuple[str, ...] = ("none", "aloha", "slotted-aloha", "csma")
"""Medium access models (module docstring, "Medium access")."""
RECEPTIONS: tuple[str, ...] = ("disk", "logdistance")
"""Reception models (module docstring, "Reception")."""
CW_COUNTINGS: tuple[str, ...] = ("dcf", "bianchi")
"""How CSMA counts its backoff down (module docstring, "Medium access")."""
CAPTURES: tuple[str, ...] = ("first", "none")
"""The disk model's rule for overlapping receptions (module docstring, "Reception")."""

LATENCY_FORMS = "const:S, uniform:LO:HI, exp:MEAN, lognormal:MEDIAN:SIGMA (seconds)"
BURST_FORM = "ge:P_GB:P_BG:LOSS_BAD"


class ChannelError(UserError, ValueError):
    """An invalid channel option (also a :class:`UserError`, so the CLI prints one line)."""


def _check_probability(name: str, value: float) -> None:
    if not 0.0 <= value <= 1.0:  # also rejects NaN
        raise ChannelError(f"{name} must be a probability in [0, 1], got {value}")


def _check_duration(name: str, value: float, *, positive: bool = False) -> None:
    bound = "> 0" if positive else ">= 0"
    if not (math.isfinite(value) and (value > 0.0 if positive else value >= 0.0)):
        raise ChannelError(f"{name} must be a finite number of seconds {bound}, got {value}")


@dataclass(frozen=True)
class ConstantLatency:
    """Every reception takes exactly ``latency_s`` seconds (``const:S``)."""

    latency_s: float

    def __post_init__(self) -> None:
        _check_duration("const latency S", self.latency_s)

    @property
    def spec(self) -> str:
        return f"const:{self.latency_s!r}"

    @property
    def mean_s(self) -> float:
        return self.latency_s

    def sample_s(self, rng: np.random.Generator, size: int) -> np.ndarray:
        """Return ``size`` latencies in seconds (no draw is taken from ``rng``)."""
        return np.full(size, self.latency_s)


@dataclass(frozen=True)
class UniformLatency:
    """Latency uniform on [``low_s``, ``high_s``] seconds (``uniform:LO:HI``)."""

    low_s: float
    high_s: float

    def __post_init__(self) -> None:
        _check_duration("uniform latency LO", self.low_s)
        _check_duration("uniform latency HI", self.high_s)
        if self.high_s < self.low_s:
            raise ChannelError(
                f"uniform latency needs LO <= HI, got LO={self.low_s} HI={self.high_s}"
            )

    @property
    def spec(self) -> str:
        return f"uniform:{self.low_s!r}:{self.high_s!r}"

    @property
    def mean_s(self) -> float:
        return 0.5 * (self.low_s + self.high_s)

    def sample_s(self, rng: np.random.Generator, size: int) -> np.ndarray:
        """Return ``size`` latencies in seconds."""
        return rng.uniform(self.low_s, self.high_s, size)


@dataclass(frozen=True)
class ExponentialLatency:
    """Exponentially distributed latency with mean ``mean_s`` seconds (``exp:MEAN``)."""

    mean_s: float

    def __post_init__(self) -> None:
        _check_duration("exp latency MEAN", self.mean_s, positive=True)

    @property
    def spec(self) -> str:
        return f"exp:{self.mean_s!r}"

    def sample_s(self, rng: np.random.Generator, size: int) -> np.ndarray:
        """Return ``size`` latencies in seconds."""
        return rng.exponential(self.mean_s, size)


@dataclass(frozen=True)
class LognormalLatency:
    """Latency ``median_s * exp(sigma * Z)``, Z ~ N(0, 1) (``lognormal:MEDIAN:SIGMA``)."""

    median_s: float
    sigma: float

    def __post_init__(self) -> None:
        _check_duration("lognormal latency MEDIAN", self.median_s, positive=True)
        if not (math.isfinite(self.sigma) and self.sigma >= 0.0):
            raise ChannelError(f"lognormal latency SIGMA must be >= 0, got {self.sigma}")

    @property
    def spec(self) -> str:
        return f"lognormal:{self.median_s!r}:{self.sigma!r}"

    @property
    def mean_s(self) -> float:
        return self.median_s * math.exp(0.5 * self.sigma**2)

    def sample_s(self, rng: np.random.Generator, size: int) -> np.ndarray:
        """Return ``size`` latencies in seconds."""
        return rng.lognormal(math.log(self.median_s), self.sigma, size)


LatencyModel = ConstantLatency | UniformLatency | ExponentialLatency | LognormalLatency

_LATENCY_MODELS: dict[str, type[LatencyModel]] = {
    "const": ConstantLatency,
    "uniform": UniformLatency,
    "exp": ExponentialLatency,
    "lognormal": LognormalLatency,
}


@dataclass(frozen=True)
class GilbertElliott:
    """Burst-loss parameters (``ge:P_GB:P_BG:LOSS_BAD``); see the module docstring.

    Parameters
    ----------
    p_good_to_bad : P_GB, per reception attempt on a link in the Good state.
    p_bad_to_good : P_BG, per reception attempt on a link in the Bad state; the mean
        length of a Bad spell is 1 / P_BG attempts.
    loss_bad : probability that a reception is lost while the link is Bad.
    """

    p_good_to_bad: float
    p_bad_to_good: float
    loss_bad: float

    def __post_init__(self) -> None:
        _check_probability("burst P_GB", self.p_good_to_bad)
        _check_probability("burst P_BG", self.p_bad_to_good)
        _check_probability("burst LOSS_BAD", self.loss_bad)

    @property
    def spec(self) -> str:
        return f"ge:{self.p_good_to_bad!r}:{self.p_bad_to_good!r}:{self.loss_bad!r}"

    @property
    def bad_fraction(self) -> float:
        """Stationary probability of the Bad state (0 when the chain never leaves Good)."""
        total = self.p_good_to_bad + self.p_bad_to_good
        return self.p_good_to_bad / total if total > 0.0 else 0.0

    def mean_loss(self, loss_good: float) -> float:
        """Long-run fraction of lost receptions when Good loses with ``loss_good``."""
        bad = self.bad_fraction
        return (1.0 - bad) * loss_good + bad * self.loss_bad


@dataclass(frozen=True)
class ChannelConfig:
    """Every channel knob, with its unit and default (see the module docstring).

    Parameters
    ----------
    latency : hop latency model (default ``const:0.005``, 5 ms).
    latency_per_link : draw latency per reception instead of per frame (default False).
    processing_s : per-hop forwarding delay at the transmitter, seconds (default 0).
    loss : reception loss probability, in the Good state when ``burst`` is set (default 0).
    burst : Gilbert-Elliott burst parameters, or None for independent losses.
    bitrate_bps : transmitter bitrate in bit/s, None for infinite (default).
    ttl : hop limit of floods sent with ``hops=None`` (default 16).
    routing : ``"flood"`` (default) or ``"shortest"``, how unicasts travel.
    mtu_bytes : largest frame on the air, bytes (default 1500; at least ``MIN_MTU_BYTES``).
    mac : medium access, one of :data:`MACS` (default ``"none"``: no contention).
    slot_s : slotted ALOHA's slot and CSMA's backoff slot, seconds (None: the defaults of
        the module docstring).
    difs_s : CSMA's DIFS, seconds (default 50e-6).
    cw_slots : CSMA's contention window, slots (default 32).
    sifs_s : CSMA's SIFS, the gap before an ACK, seconds (default 10e-6; below DIFS when
        unicasts are acknowledged, i.e. with ``routing="shortest"``).
    ack_bytes : a CSMA ACK frame, bytes (default 14).
    retry_limit : CSMA's retransmissions of an unacknowledged unicast (default 7).
    cw_max_slots : CSMA's largest contention window, slots (default 1024; >= cw_slots).
    cw_counting : how CSMA's backoff counts down, one of :data:`CW_COUNTINGS` (default
        ``"dcf"``).
    reception : ``"disk"`` (default) or ``"logdistance"`` (``netsim.radio.reception``).
    tx_power_dbm, reference_loss_db, path_loss_exponent, noise_dbm, sinr_threshold_db,
    fading : the log-distance model's transmit power (dBm, default 20), loss at 1 m (dB,
        40), exponent (2.7), noise floor (dBm, -95), SINR threshold (dB, 10) and fading
        (``none``, ``rayleigh``, ``nakagami:M``).
    sensing_range_m : a shared medium's carrier-sense and interference range, metres
        (None, the default: the graph neighbours; needs ``reception="logdistance"``).
    capture : the disk model's rule for overlapping receptions, one of :data:`CAPTURES`
        (default ``"first"``).
    """

    latency: LatencyModel = ConstantLatency(0.005)
    latency_per_link: bool = False
    processing_s: float = 0.0
    loss: float = 0.0
    burst: GilbertElliott | None = None
    bitrate_bps: float | None = None
    ttl: int = 16
    routing: Routing = "flood"
    mtu_bytes: int = 1500
    mac: str = "none"
    slot_s: float | None = None
    difs_s: float = 50e-6
    cw_slots: int = 32
    sifs_s: float = 10e-6
    ack_bytes: int = 14
    retry_limit: int = 7
    cw_max_slots: int = 1024
    cw_counting: str = "dcf"
    reception: str = "disk"
    tx_power_dbm: float = 20.0
    reference_loss_db: float = 40.0
    path_loss_exponent: float = 2.7
    noise_dbm: float = -95.0
    sinr_threshold_db: float = 10.0
    fading: str = "none"
    sensing_range_m: float | None = None
    capture: str = "first"

    def __post_init__(self) -> None:
        if not isinstance(self.latency, tuple(_LATENCY_MODELS.values())):
            raise ChannelError(f"latency must be a latency model, got {self.latency!r}")
        if not isinstance(self.latency_per_link, bool):
            raise ChannelError(
                f"latency_per_link must be True or False, got {self.latency_per_link!r}"
            )
        _check_duration("processing_s", self.processing_s)
        _check_probability("loss", self.loss)
        if self.burst is not None and not isinstance(self.burst, GilbertElliott):
            raise ChannelError(f"burst must be a GilbertElliott or None, got {self.burst!r}")
        if self.bitrate_bps is not None and not (
            math.isfinite(self.bitrate_bps) and self.bitrate_bps > 0
        ):
            raise ChannelError(f"bitrate_bps must be > 0 bit/s or None, got {self.bitrate_bps}")
        if (
            isinstance(self.ttl, bool)
            or not isinstance(self.ttl, int)
            or not 1 <= self.ttl <= MAX_TTL
        ):
            raise ChannelError(f"ttl must be an integer in [1, {MAX_TTL}] hops, got {self.ttl!r}")
        if self.routing not in ROUTINGS:
            raise ChannelError(
                f"routing must be one of {', '.join(ROUTINGS)}, got {self.routing!r}"
            )
        if (
            isinstance(self.mtu_bytes, bool)
            or not isinstance(self.mtu_bytes, int)
            or not MIN_MTU_BYTES <= self.mtu_bytes <= MAX_MTU_BYTES
        ):
            raise ChannelError(
                f"mtu_bytes must be an integer in [{MIN_MTU_BYTES}, {MAX_MTU_BYTES}] bytes, "
                f"got {self.mtu_bytes!r}"
            )
        if self.mac not in MACS:
            raise ChannelError(f"mac must be one of {', '.join(MACS)}, got {self.mac!r}")
        if self.mac != "none":
            if self.bitrate_bps is None:
                raise ChannelError(
                    f"--mac {self.mac} needs a finite --bitrate: a frame that takes no time on "
                    "the air cannot collide"
                )
            if self.latency_per_link:
                raise ChannelError(
                    f"--mac {self.mac} draws the access itself; --latency-per-link would give "
                    "one frame several arrival instants: leave it out"
                )
        if self.slot_s is not None and not (math.isfinite(self.slot_s) and self.slot_s > 0):
            raise ChannelError(f"slot_s must be a positive number of seconds, got {self.slot_s}")
        _check_duration("difs_s", self.difs_s)
        _check_duration("sifs_s", self.sifs_s)
        # Only acknowledged unicasts (the hops of routing="shortest") have an ACK that must
        # win the medium before anyone's DIFS ends; broadcasts never wait SIFS, so a short
        # DIFS is theirs to choose.
        if self.routing == "shortest" and self.sifs_s >= self.difs_s:
            raise ChannelError(
                f"sifs_s must be shorter than difs_s ({self.difs_s:g} s), got {self.sifs_s:g}: "
                "an ACK must win the medium before anyone's DIFS ends"
            )
        for name, low, high in (
            ("cw_slots", 1, MAX_CW_SLOTS),
            ("ack_bytes", 1, self.mtu_bytes),
            ("retry_limit", 0, MAX_RETRY_LIMIT),
            ("cw_max_slots", self.cw_slots, MAX_CW_SLOTS),
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
                raise ChannelError(f"{name} must be an integer in [{low}, {high}], got {value!r}")
        if self.cw_counting not in CW_COUNTINGS:
            raise ChannelError(
                f"cw_counting must be one of {', '.join(CW_COUNTINGS)}, got {self.cw_counting!r}"
            )
        if self.capture not in CAPTURES:
            raise ChannelError(
                f"capture must be one of {', '.join(CAPTURES)}, got {self.capture!r}"
            )
        if self.reception not in RECEPTIONS:
            raise ChannelError(
                f"reception must be one of {', '.join(RECEPTIONS)}, got {self.reception!r}"
            )
        for name in ("tx_power_dbm", "reference_loss_db", "noise_dbm", "sinr_threshold_db"):
            if not math.isfinite(getattr(self, name)):
                raise ChannelError(f"{name} must be a finite number, got {getattr(self, name)}")
        if not (math.isfinite(self.path_loss_exponent) and self.path_loss_exponent > 0):
            raise ChannelError(
                f"path_loss_exponent must be a number > 0, got {self.path_loss_exponent}"
            )
        kind, has_shape, shape = self.fading.partition(":")
        ok = kind in ("none", "rayleigh") and not has_shape
        if kind == "nakagami" and has_shape:
            try:
                ok = math.isfinite(float(shape)) and float(shape) >= 0.5
            except ValueError:
                ok = False
        if not ok:
            raise ChannelError(
                f"fading must be none, rayleigh or nakagami:M (M >= 0.5), got {self.fading!r}"
            )
        if self.fading != "none" and self.reception != "logdistance":
            raise ChannelError("--fading needs --reception logdistance (a disk does not fade)")
        if self.capture != "first" and self.reception != "disk":
            raise ChannelError(
                "--capture is the disk model's rule: the log-distance model captures by SINR"
            )
        if self.sensing_range_m is not None:
            if not (math.isfinite(self.sensing_range_m) and self.sensing_range_m > 0):
                raise ChannelError(
                    f"sensing_range_m must be a positive number of metres, got "
                    f"{self.sensing_range_m}"
                )
            if self.mac == "none" or self.reception != "logdistance":
                raise ChannelError(
                    "--sensing-range needs a shared medium (--mac) and --reception logdistance "
                    "(the range is measured between the UAVs' positions)"
                )

    @property
    def radio_range_m(self) -> float:
        """Where the mean SNR of the log-distance model meets the threshold, metres."""
        margin_db = (
            self.tx_power_dbm - self.reference_loss_db - self.noise_dbm - self.sinr_threshold_db
        )
        return max(1.0, 10.0 ** (margin_db / (10.0 * self.path_loss_exponent)))

    @property
    def slot_length_s(self) -> float:
        """The MAC's slot, seconds (module docstring); needs a bitrate for slotted ALOHA."""
        if self.slot_s is not None:
            return self.slot_s
        if self.mac == "slotted-aloha":
            assert self.bitrate_bps is not None
            return 8.0 * self.mtu_bytes / self.bitrate_bps
        return 20e-6

    def loss_process(self, n_nodes: int, rng: np.random.Generator) -> LossProcess:
        """Return a fresh per-run loss process over ``n_nodes`` nodes drawing from ``rng``."""
        if self.burst is None:
            return BernoulliLoss(self.loss, rng)
        return GilbertElliottLoss(self.burst, self.loss, n_nodes, rng)


class DrawBuffer:
    """Draws from ``draw(block)`` a block at a time, handed out one Python float per call.

    One numpy call per reception would dominate the network's hot path; a block of
    draws from the same generator keeps every result a pure function of the seed
    (the order of calls is fixed by the simulation's event order).
    """

    __slots__ = ("_block", "_draw", "_values")

    def __init__(self, draw: Callable[[int], np.ndarray], block: int = 1024) -> None:
        self._draw = draw
        self._block = block
        # Kept reversed, so that handing out the next draw is one list.pop().
        self._values: list[float] = []

    def __call__(self) -> float:
        values = self._values
        if not values:
            values.extend(reversed(self._draw(self._block).tolist()))
        return values.pop()


class LossProcess(Protocol):
    """Per-run, possibly stateful, reception loss over the directed links of a graph."""

    def split(self, sender: int, receivers: Sequence[int]) -> tuple[Sequence[int], Sequence[int]]:
        """Return (received, lost): ``receivers`` partitioned, order kept (read-only)."""
        ...


class BernoulliLoss:
    """Each reception lost independently with probability ``loss``."""

    def __init__(self, loss: float, rng: np.random.Generator) -> None:
        self._loss = loss
        self._uniform = DrawBuffer(rng.random)

    def split(self, sender: int, receivers: Sequence[int]) -> tuple[Sequence[int], Sequence[int]]:
        """Return (received, lost) for one transmission of ``sender``."""
        if self._loss == 0.0:  # the lossless default takes no draws at all, nor copies
            return receivers, ()
        received: list[int] = []
        lost: list[int] = []
        for receiver in receivers:
            (lost if self._uniform() < self._loss else received).append(receiver)
        return received, lost


class GilbertElliottLoss:
    """Gilbert-Elliott loss with one Markov chain per directed link (sender, receiver)."""

    def __init__(
        self, burst: GilbertElliott, loss_good: float, n_nodes: int, rng: np.random.Generator
    ) -> None:
        self._burst = burst
        self._loss_good = loss_good
        self._n = n_nodes
        # bytearray: one flag per directed link, 1 = Bad, stationary start.
        self._bad = bytearray((rng.random(n_nodes * n_nodes) < burst.bad_fraction).tolist())
        self._uniform = DrawBuffer(rng.random)

    def split(self, sender: int, receivers: Sequence[int]) -> tuple[list[int], list[int]]:
        """Return (received, lost) for one transmission of ``sender``."""
        burst, uniform = self._burst, self._uniform
        received: list[int] = []
        lost: list[int] = []
        for receiver in receivers:
            link = sender * self._n + receiver
            if self._bad[link]:
                bad = uniform() >= burst.p_bad_to_good
            else:
                bad = uniform() < burst.p_good_to_bad
            self._bad[link] = bad
            p_loss = burst.loss_bad if bad else self._loss_good
            (lost if uniform() < p_loss else received).append(receiver)
        return received, lost


def _numbers(spec: str, name: str, text: str, count: int, form: str) -> list[float]:
    fields = text.split(":") if text else []
    if len(fields) != count:
        raise ChannelError(f"{name} {spec!r} needs {count} number(s): {form}")
    try:
        return [float(f) for f in fields]
    except ValueError:
        raise ChannelError(f"{name} {spec!r} has a non-number; expected {form}") from None


def parse_latency(spec: str) -> LatencyModel:
    """Parse a latency spec into a model.

    Forms: ``const:S``, ``uniform:LO:HI``, ``exp:MEAN``, ``lognormal:MEDIAN:SIGMA``;
    all parameters are seconds except SIGMA (dimensionless). Raises
    :class:`ChannelError` naming the valid forms on any malformed spec.
    """
    model, _, params = spec.partition(":")
    cls = _LATENCY_MODELS.get(model)
    if cls is None:
        raise ChannelError(f"latency must be one of {LATENCY_FORMS}, got {spec!r}")
    arity = len(cls.__dataclass_fields__)
    return cls(*_numbers(spec, "latency", params, arity, LATENCY_FORMS))


def parse_burst(spec: str) -> GilbertElliott:
    """Parse a Gilbert-Elliott burst spec ``ge:P_GB:P_BG:LOSS_BAD`` (three probabilities)."""
    model, _, params = spec.partition(":")
    if model != "ge":
        raise ChannelError(f"burst must be {BURST_FORM}, got {spec!r}")
    return GilbertElliott(*_numbers(spec, "burst", params, 3, BURST_FORM))
