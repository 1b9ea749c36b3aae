"""The flight: the paper's kinematics, what each UAV could do to each target, and the strike.

Beside the radio, below everything that decides (it imports no radio and no protocol agent).
Read in this order:

- :mod:`~netsim.flight.roots`: Brent's method, the root finder the kinematics solve with;
- :mod:`~netsim.flight.kinematics`: the Eq. 8 point mass, its integrator, the closed forms;
- :mod:`~netsim.flight.plan`: the arc-tangent plan of Fig. 2 and the feasibility A_ij;
- :mod:`~netsim.flight.guidance`: the guidance that flies a plan;
- :mod:`~netsim.flight.engagement`: the engagement table (feasibility, t_min, gains);
- :mod:`~netsim.flight.timing`: when each team can arrive together, and the straight leg's
  controller that makes each UAV on time;
- :mod:`~netsim.flight.flying`: flying a decision, every UAV on one sample grid;
- :mod:`~netsim.flight.outcome`: what the strike achieved, scored on what was flown.
"""
