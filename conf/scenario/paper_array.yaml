# The paper's scene (4 UAVs, one static jammer, the authors' 100 test inputs) with an adaptive
# array on every UAV instead of the paper's null-steering pattern: a 4-element ULA (antenna=array)
# that steers toward each partner and nulls the jammer. `antenna=...` on the command line wins.
defaults:
  - override /antenna@_global_.antenna: array
name: world
label: paper_array
n_uavs: 4
jammers:
  - [0.0, 120.0, 500.0, 500.0]
motion:
  model: static
scenes: 100
scale_cells: true
altitude_m: null
train_scenes: 2000
jammer_obs: position
bearing_noise_deg: 5.0
nulls: strongest
inputs: paper
