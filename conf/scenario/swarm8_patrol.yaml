# 8 UAVs, one jammer patrolling 250 m north of the corridor: out 170 m along +x and back at
# 20 m/s (223 m over the 11.15 s epoch), so it faces the swarm from a changing bearing.
defaults:
  - world      # every key and default of the world scenario (uavswarm.problems.worlds.WorldConfig)
  - _self_
label: swarm8_patrol
jammers:
- [0.0, 170.0, 250.0, 250.0]
motion:
  model: patrol
  waypoints:
  - [170.0, 0.0]
  speed_mps: 20.0
