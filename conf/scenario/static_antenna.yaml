name: static_antenna   # nulls only, the four formations of uavswarm.problems.epoch.FORMATIONS
jammers: [[30.0, 500.0], [90.0, 500.0], [0.0, 30.0], [1000.0, 30.0]]
