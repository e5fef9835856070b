# 8 UAVs (85 x 85 m cells), two static jammers: one north, one south of the corridor.
# Every UAV's single null points at its strongest jammer; the other jams it at full gain.
name: world
label: swarm8_two_jammers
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
