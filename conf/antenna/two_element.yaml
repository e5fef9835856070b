# a 2-element endfire array steered to a null (uavswarm.physics.antenna.TwoElementNullPattern)
pattern: two_element
spacing_wavelengths: 0.25
floor_db: -40.0
