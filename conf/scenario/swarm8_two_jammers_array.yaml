# swarm8_two_jammers with a 4-element ULA on every UAV: it nulls both jammers (up to 3), where the
# paper's pattern has one null for the strongest.
defaults:
  - override /antenna@_global_.antenna: array
name: world
label: swarm8_two_jammers_array
n_uavs: 8
jammers:
  - [0.0, 170.0, 500.0, 500.0]
  - [0.0, 170.0, -420.0, -420.0]
motion:
  model: static
scenes: 50
scale_cells: true
altitude_m: null
train_scenes: 2000
jammer_obs: position
bearing_noise_deg: 5.0
nulls: strongest
inputs: null
