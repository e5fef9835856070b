# radio=standard: the paper's equations (RadioConfig.preset("standard")). Every value can be
# overridden (radio.pl_exponent=3.5); the values here equal the preset's (tested).
preset: standard
wavelength_m: 0.125
bandwidth_hz: 20000000.0
uav_power_dbm: 20.0
jammer_power_dbm: 100.0
noise_dbm: -100.0
d0_m: 1.0
distance_floor_m: null     # null: d0 (distances clamp to d0)
pl_d0_db: 30.0
pl_exponent: 2.7
min_separation_m: 20.0
alpha: 1.0
beta: 1.0
shadowing_sigma_db: 0.0
