# a 6-element uniform circular array, adjacent elements half a wavelength apart (5 nulls)
defaults:
  - array      # every key and default of the adaptive array (uavswarm.physics.antenna.ArrayAntenna)
  - _self_
layout: uca
elements: 6
