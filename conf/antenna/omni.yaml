# an isotropic UAV antenna (uavswarm.physics.antenna.OmniPattern)
pattern: omni
gain: 0.0
