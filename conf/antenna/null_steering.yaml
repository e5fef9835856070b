pattern: null_steering
