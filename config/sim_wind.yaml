# Preset over config/sim.yaml: the thesis' lake day (5.2: "wind up to 5 m/s").
#   --params-file config/sim.yaml --params-file config/sim_wind.yaml
# 5 m/s from the west (blowing toward +x, east): 0.9 N on the bow profile, 1.5 N broadside.
# Gusts: a stronger bounded disturbance; a 0.05 m/s wind-driven surface drift.
simulator:
  ros__parameters:
    environment:
      wind_speed: 5.0
      wind_from_deg: 270.0            # a west wind (compass deg it blows from)
      current_velocity: [0.05, 0.0]
      disturbance_std: [0.8, 0.8, 0.1]
      disturbance_bound: [2.4, 2.4, 0.3]
      disturbance_period: 0.5
