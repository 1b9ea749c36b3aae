"""The flight: the paper's kinematics, what each UAV could do to each target, and the strike.

Beside the radio, below everything that decides (it imports no radio and no protocol agent).
Read in this order:

- :mod:`~netsim.flight.roots`: Brent's method, the root finder the kinematics solve with;
- :mod:`~netsim.flight.kinematics`: Eq. 8 point mass, the arc-tangent plan, its guidance;
- :mod:`~netsim.flight.engagement`: the engagement table (feasibility, t_min, gains);
- :mod:`~netsim.flight.flying`: flying a decision so that each team arrives together;
- :mod:`~netsim.flight.outcome`: what the strike achieved, scored on what was flown.
"""
