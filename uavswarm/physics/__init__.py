"""The physics layer: what the world does, with no notion of a plan or a learner.

- :mod:`~uavswarm.physics.radio`: the batched radio kernel (link budget, SINR, Shannon capacity,
  routed links, fitness F = C_avg^alpha * C_min^beta);
- :mod:`~uavswarm.physics.antenna`: the UAVs' and the jammer's antenna patterns and arrays;
- :mod:`~uavswarm.physics.jammers`: how jammers move;
- :mod:`~uavswarm.physics.geometry`: cells, the corridor, timeslot motion, the speed limit, the
  collision rules and the repair.

Imports only the package's base helpers (``uavswarm._checks``, ``_fingerprint``, ``_io``, ``threads``).
"""
