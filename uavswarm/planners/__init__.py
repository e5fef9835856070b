"""The planners layer: search for plans of a problem.

- :mod:`~uavswarm.planners.ga`, :mod:`~uavswarm.planners.cmaes`, :mod:`~uavswarm.planners.gradient`,
  :mod:`~uavswarm.planners.exhaustive`: the searches;
- :mod:`~uavswarm.planners.optimize`: one entry point over the searches (``optimize``) and the
  planner configurations' names;
- :mod:`~uavswarm.planners.solution`: what every epoch planner returns (``EpochSolution``);
- :mod:`~uavswarm.planners.scenarios`: the paper's scenarios (static antennas, static formation,
  progressing swarm, mission, Adaptive Movement Model) and the baselines.

Imports the physics and problems layers.
"""
