# radio=released: the authors' notebooks, their four quirks included (README, MODEL.md 1(a)-(d));
# the values here equal RadioConfig.preset("released")'s (tested).
preset: released
wavelength_m: 0.125
bandwidth_hz: 20000000.0
uav_power_dbm: 20.0
jammer_power_dbm: 100.0
noise_dbm: -100.0
d0_m: 1.0
distance_floor_m: 1.0e-06  # (d): no clamp at d0; this floor only keeps d = 0 finite
pl_d0_db: 30.0
pl_exponent: 2.7
min_separation_m: 20.0
alpha: 1.0
beta: 1.0
shadowing_sigma_db: 0.0
