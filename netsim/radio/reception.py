"""Reception against distance: log-distance path loss, an SINR threshold, and fading.

With ``ChannelConfig.reception = "disk"`` (the default) a neighbour in the graph hears a
frame unless the channel's loss draw says otherwise. With ``"logdistance"`` a reception
also needs enough signal over noise and interference:

- **Mean received power** at distance d (m): ``P_rx = P_tx - PL0 - 10 n log10(d / 1 m)``
  dBm (``tx_power_dbm``, ``reference_loss_db`` at 1 m, ``path_loss_exponent`` n; d is
  at least 1 m).
- **Fading** multiplies the power by an independent draw per reception: none, Rayleigh
  (exponential power of mean 1) or Nakagami-m (gamma power of shape m and mean 1,
  ``nakagami:M``; m = 1 is Rayleigh, large m approaches no fading).
- **Decoding**: a reception succeeds when ``P_signal / (N + sum of the powers of the other
  transmissions reaching the receiver meanwhile) >= SINR threshold`` (``noise_dbm``,
  ``sinr_threshold_db``). Without a shared medium (``--mac none``) there is no
  interference and this is an SNR test. With one, a strong frame survives a weak
  overlapping one: *capture*. A reception that fails with no interferer is *faded*
  (counted as ``faded``, drawn as lost); one that fails because of interferers collided.
- **Range**: the distance at which the mean SNR meets the threshold,
  ``range_m = 10^((P_tx - PL0 - N - threshold) / (10 n))``; the topology ``radio`` is the
  unit disk of that radius (so links and reception agree), moving with the UAVs as
  ``disk:R`` does. Interference reaches a receiver from its graph neighbours only.

Defaults: 20 dBm, 40 dB at 1 m (2.4 GHz free space), n = 2.7 (air to air, near ground),
noise -95 dBm, threshold 10 dB: a range of 255 m.
"""

from __future__ import annotations

import numpy as np

from netsim.radio.channel import ChannelConfig, DrawBuffer


def dbm_to_mw(dbm: float | np.ndarray) -> float | np.ndarray:
    """Power in mW of ``dbm``."""
    return 10.0 ** (np.asarray(dbm, dtype=float) / 10.0)


class ReceptionModel:
    """The log-distance model of one run (module docstring).

    Parameters
    ----------
    channel : its knobs (``tx_power_dbm`` ... ``fading``).
    rng : the run's generator (fading draws, in event order).
    """

    def __init__(self, channel: ChannelConfig, rng: np.random.Generator) -> None:
        self.tx_power_dbm = channel.tx_power_dbm
        self.reference_loss_db = channel.reference_loss_db
        self.exponent = channel.path_loss_exponent
        self.noise_mw = float(dbm_to_mw(channel.noise_dbm))
        self.threshold = float(dbm_to_mw(channel.sinr_threshold_db))
        self.range_m = channel.radio_range_m
        fading, _, shape = channel.fading.partition(":")
        self._fade: DrawBuffer | None = None
        if fading == "rayleigh":
            self._fade = DrawBuffer(lambda size: rng.exponential(1.0, size))
        elif fading == "nakagami":
            m = float(shape)
            self._fade = DrawBuffer(lambda size: rng.gamma(m, 1.0 / m, size))

    def mean_dbm(self, distance_m: np.ndarray) -> np.ndarray:
        """Mean received power (dBm) at ``distance_m`` (at least 1 m)."""
        d = np.maximum(np.asarray(distance_m, dtype=float), 1.0)
        return self.tx_power_dbm - self.reference_loss_db - 10.0 * self.exponent * np.log10(d)

    def powers_mw(self, sender_m: np.ndarray, receivers_m: np.ndarray) -> list[float]:
        """Received powers (mW, faded) at ``receivers_m`` (k, 3) of one transmission."""
        distance = np.linalg.norm(receivers_m - sender_m, axis=1)
        powers = dbm_to_mw(self.mean_dbm(distance)).tolist()
        if self._fade is not None:
            fade = self._fade
            powers = [p * fade() for p in powers]
        return powers

    def decodes(self, signal_mw: float, interference_mw: float = 0.0) -> bool:
        """Is the SINR at or above the threshold?"""
        return signal_mw >= self.threshold * (self.noise_mw + interference_mw)
