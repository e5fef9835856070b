# swarm16_3d with a 4-element ULA on every UAV (a horizontal array: each steering vector at its
# direction's elevation, the horizontal part cos(el) of the direction): three nulls, one at each
# jammer, where the paper's pattern has one null for the strongest.
defaults:
  - world      # every key and default of the world scenario (uavswarm.problems.worlds.WorldConfig)
  - override /antenna@_global_.antenna: array
  - _self_
label: swarm16_3d_array
n_uavs: 16
jammers:
- [0.0, 240.0, 500.0, 500.0, 10.0, 30.0]
- [0.0, 240.0, -420.0, -420.0, 50.0, 80.0]
- [-400.0, -400.0, 0.0, 120.0, 150.0, 250.0]
scenes: 30
altitude_m: [30.0, 120.0]
