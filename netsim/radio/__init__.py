"""The radio: what happens to a frame between the UAVs, and who can hear whom.

The lowest layer of ``netsim`` (it imports only ``netsim.errors`` and ``protocol.base``'s
message types). Read in this order:

- :mod:`~netsim.radio.channel`: one hop's latency, loss and bitrate (``ChannelConfig``,
  every knob of the radio);
- :mod:`~netsim.radio.reception`: reception against distance (path loss, fading, SINR);
- :mod:`~netsim.radio.mac`: medium access on a shared channel (ALOHA, slotted ALOHA, CSMA);
- :mod:`~netsim.radio.traffic`: what the network counts and logs;
- :mod:`~netsim.radio.network`: carrying frames across the graph (broadcast, flooding,
  routing);
- :mod:`~netsim.radio.topology`: the communication graphs (named, generated, range-based).

Nothing here knows of protocols' contents, of kinematics or of time beyond the SimPy
environment it is handed.
"""
