name: static_formation
optimise_nulls: true   # false: positions only, nulls at the jammer
jammers: [[0.0, 500.0], [60.0, 500.0], [120.0, 500.0]]
