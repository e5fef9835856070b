# The paper's scene (4 UAVs, one static jammer, the authors' 100 test inputs) with an adaptive
# array on every UAV instead of the paper's null-steering pattern: a 4-element ULA (antenna=array)
# that steers toward each partner and nulls the jammer. `antenna=...` on the command line wins.
defaults:
  - world      # every key and default of the world scenario (uavswarm.problems.worlds.WorldConfig)
  - override /antenna@_global_.antenna: array
  - _self_
label: paper_array
n_uavs: 4
jammers:
- [0.0, 120.0, 500.0, 500.0]
scenes: 100
inputs: paper
