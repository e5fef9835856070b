# 8 UAVs, one jammer patrolling 250 m north of the corridor: out 170 m along +x and back at
# 20 m/s (223 m over the 11.15 s epoch), so it faces the swarm from a changing bearing.
name: world
label: swarm8_patrol
n_uavs: 8
jammers:
  - [0.0, 170.0, 250.0, 250.0]
motion:
  model: patrol
  waypoints: [[170.0, 0.0]]
  speed_mps: 20.0
scenes: 50
scale_cells: true
altitude_m: null
train_scenes: 2000
jammer_obs: position
bearing_noise_deg: 5.0
nulls: strongest
inputs: null
