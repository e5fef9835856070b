"""The learning layer: data sets taught by the planners, the supervised learners, the environment
and PPO.

- :mod:`~uavswarm.learning.datasets`: the GA data sets of the paper (resumable, sharded);
- :mod:`~uavswarm.learning.world_datasets`: planner-taught data sets of a world;
- :mod:`~uavswarm.learning.sl`: KNN, Random Forest and XGBoost planners;
- :mod:`~uavswarm.learning.env`: the batched environment and its gymnasium and rsl-rl front ends;
- :mod:`~uavswarm.learning.rl`: PPO (rsl-rl) with a behaviour-cloning warm start.

Imports the physics, problems and planners layers.
"""
