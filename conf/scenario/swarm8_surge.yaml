# 8 UAVs, one jammer 300 m north that closes on the swarm's centroid at 20 m/s (as swarm8_reactive)
# and surges: after every timeslot whose weakest link (C_min) reaches 10 kbit/s it adds 3 dB to its
# power (up to +12 dB), after any other it takes 1 dB off. It reacts to what the swarm does; the
# planners face it as an oracle (each candidate plan meets its own jammer), the closed-loop agents
# see only the power they receive.
defaults:
  - world      # every key and default of the world scenario (uavswarm.problems.worlds.WorldConfig)
  - _self_
label: swarm8_surge
jammers:
- [0.0, 170.0, 300.0, 300.0]
motion: {model: reactive, speed_mps: 20.0}
power: {model: reactive, threshold_bps: 10000.0, step_db: 3.0, decay_db: 1.0, min_db: 0.0, max_db: 12.0}
