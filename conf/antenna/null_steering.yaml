# the paper's null-steering pattern (uavswarm.physics.antenna.NullSteeringPattern; values = its defaults, tested)
pattern: null_steering
null_db: -30.0
knee_deg: 40.0
knee_db: -15.0
tanh_amplitude_db: 25.0
tanh_scale_deg: 50.0
