# swarm8_two_jammers with a 4-element ULA on every UAV: it nulls both jammers (up to 3), where the
# paper's pattern has one null for the strongest.
defaults:
  - world      # every key and default of the world scenario (uavswarm.problems.worlds.WorldConfig)
  - override /antenna@_global_.antenna: array
  - _self_
label: swarm8_two_jammers_array
jammers:
- [0.0, 170.0, 500.0, 500.0]
- [0.0, 170.0, -420.0, -420.0]
