# Preset over config/sim.yaml + config/sim_wind.yaml: the 5 m/s lake day with gusts and chop.
#   --params-file config/sim.yaml --params-file config/sim_wind.yaml \
#   --params-file config/sim_gusty.yaml           (scripts/mission.sh --wind ... --gusts)
# Gusts: 20 % turbulence intensity (1 m/s std about the 5 m/s mean, correlation time 8 s, i.e.
# an integral length of ~40 m near the surface) and the direction wandering by 0.2 rad std over
# 20 s. Chop: fetch-limited waves of ~5 cm at 0.7-1.4 Hz push the 0.8 m hull with up to 1 N
# along the wind and turn it with up to 0.1 N m.
simulator:
  ros__parameters:
    environment:
      gust_speed_std: 1.0
      gust_time_constant: 8.0
      gust_direction_std: 0.2
      gust_direction_time_constant: 20.0
      wave_force_amplitude: 1.0
      wave_moment_amplitude: 0.1
      wave_frequencies: [0.7, 1.0, 1.4]
