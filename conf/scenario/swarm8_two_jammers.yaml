# 8 UAVs (85 x 85 m cells), two static jammers: one north, one south of the corridor.
# Every UAV's single null points at its strongest jammer; the other jams it at full gain.
defaults:
  - world      # every key and default of the world scenario (uavswarm.problems.worlds.WorldConfig)
  - _self_
label: swarm8_two_jammers
jammers:
- [0.0, 170.0, 500.0, 500.0]
- [0.0, 170.0, -420.0, -420.0]
