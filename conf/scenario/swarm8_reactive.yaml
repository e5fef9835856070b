# 8 UAVs, one jammer 300 m north that closes on the swarm's centroid at 20 m/s (it reacts to the
# plan: each candidate plan meets its own jammer path).
name: world
label: swarm8_reactive
n_uavs: 8
jammers:
  - [0.0, 170.0, 300.0, 300.0]
motion:
  model: reactive
  speed_mps: 20.0
scenes: 50
scale_cells: true
altitude_m: null
train_scenes: 2000
jammer_obs: position
bearing_noise_deg: 5.0
nulls: strongest
inputs: null
