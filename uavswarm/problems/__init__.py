"""The problems layer: what is asked, and how an answer is scored.

- :mod:`~uavswarm.problems.epoch`: the one-epoch problem (``EpochProblem``) and its scorer;
- :mod:`~uavswarm.problems.inputs`: the paper's test inputs and discrete grids;
- :mod:`~uavswarm.problems.worlds`: worlds beyond the paper (N UAVs, moving jammers, 3-D);
- :mod:`~uavswarm.problems.metrics`: the paper's metrics of a set of plans;
- :mod:`~uavswarm.problems.plots`: figures of patterns, plans and curves.

Imports the physics layer only.
"""
