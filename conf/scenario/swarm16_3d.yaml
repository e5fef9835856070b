# 16 UAVs in 3-D (120 x 120 m cells, altitudes 30-120 m), three static jammers: one north on a
# mast, one south on a hill, one west in the air. Every UAV points its null at its strongest
# jammer in azimuth and elevation; starts are 20 m apart in 3-D.
defaults:
  - world      # every key and default of the world scenario (uavswarm.problems.worlds.WorldConfig)
  - _self_
label: swarm16_3d
n_uavs: 16
jammers:
- [0.0, 240.0, 500.0, 500.0, 10.0, 30.0]
- [0.0, 240.0, -420.0, -420.0, 50.0, 80.0]
- [-400.0, -400.0, 0.0, 120.0, 150.0, 250.0]
scenes: 30
altitude_m: [30.0, 120.0]
