# an isotropic UAV antenna (uavswarm.antenna.OmniPattern)
pattern: omni
gain: 0.0
