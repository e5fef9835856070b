# 8 UAVs, one jammer 300 m north that closes on the swarm's centroid at 20 m/s (it reacts to the
# plan: each candidate plan meets its own jammer path).
defaults:
  - world      # every key and default of the world scenario (uavswarm.problems.worlds.WorldConfig)
  - _self_
label: swarm8_reactive
jammers:
- [0.0, 170.0, 300.0, 300.0]
motion: {model: reactive, speed_mps: 20.0}
