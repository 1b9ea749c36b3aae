"""The swarm at work: agents deciding over the radio while the UAVs fly, and the mission.

Above the radio and the flight, below the run (``netsim.runner``), which wires them from
a configuration. Read in this order:

- :mod:`~netsim.swarm.simulation`: the decision's event loop, one host per UAV feeding its
  protocol agent the messages the network delivers;
- :mod:`~netsim.swarm.mobility`: where the UAVs are while they talk, the links that moves
  give, fresh gains, cut links and jammers;
- :mod:`~netsim.swarm.verdict`: how a decision ended (converged, disagreement, ...) and
  what it decided;
- :mod:`~netsim.swarm.mission`: each UAV's life as a SimPy process, and restrike waves.
"""
