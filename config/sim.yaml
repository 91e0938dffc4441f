# Hull simulator (usv_sim simulator): documented defaults.
#   ros2 run usv_sim simulator --ros-args --params-file config/sim.yaml
# Layer a preset on top, e.g. the thesis' lake day: --params-file config/sim_wind.yaml
# Units SI, angles rad, vectors in map (east, north) unless said otherwise.
simulator:
  ros__parameters:
    # --- pacing and outputs ------------------------------------------------------------------
    real_time_factor: 1.0       # sim s per wall s (alone: real time; mission.sh and the launch files
                                #   pass StackOptions.real_time_factor); <= 0 = as fast as possible
    batch_time: 0.02            # sim s per wall tick (tick = batch_time / factor, >= 1 ms):
                                # commands act within the same sim delay at every factor
    max_steps_per_tick: 100     # cap per tick; when behind, the sim slows instead of bursting
    fast_batch_time: 0.1        # sim s per tick when real_time_factor <= 0 (= command latency)
    dt: 0.01                    # RK4 physics step (s); every rate below must divide 1/dt
    clock_hz: 20.0              # /clock in sim time: the loop runs on data; clocks only time out
    ground_truth_hz: 20.0       # sim/ground_truth (nav_msgs/Odometry, map -> base_link): evaluation
    enable_imu: true            # imu/data, 100 Hz (imu.rate_hz)
    enable_gps: true            # gps/fix, 10 Hz (gps.rate_hz)
    publish_no_fix: true        # outages: publish STATUS_NO_FIX fixes (false: publish nothing)
    seed: 0                     # disturbance and sensor noise (same seed = same run)
    plant_seed: -1              # -1: the hull is the controller's model; N >= 0: a perturbed hull
                                # drawn by usv_sim.plant.draw_plant(N) (mass/inertia +-25 %,
                                # added mass and drag +-50 %, thruster gain +-15 %, dead band
                                # <= 5 % PWM, delay <= 0.1 s, centre of mass <= 5 cm)
    # --- obstacles (usv_sim.obstacles; file format in config/missions/README.md) ------------
    obstacles: ""               # '' none | random:K (K seeded obstacles) | an obstacle GeoJSON;
                                # needs mission_file (the lake they float on)
    obstacle_seed: -1           # random obstacles and their walks; -1 = seed
    # --- where map is, and the start pose: one of mission_file or datum is required --------
    x: 0.0                      # m in map; a mission file's home wins over x, y
    y: 0.0
    yaw: 0.0
    mission_file: ""            # e.g. config/missions/paper_lake.geojson: its usv.datum is map
    datum: []                   # [lat, lon] deg WGS84, the map origin without a mission file
    # --- a fleet in one world (scripts/mission.sh --boats N) ----------------------------------
    boats: []                   # [] one hull on the node's own topics; [boat1, boat2, ...]: one
                                # hull per namespace (/boat1/imu/data, ...), one /clock
    boat_homes: []              # with boats: [x1, y1, x2, y2, ...] m in map, the start positions
    # --- thruster commands -------------------------------------------------------------------
    command_timeout: 0.5        # sim s without a valid command -> zero thrust
    max_command_age: 5.0        # reject stamps older (or newer) than this vs sim time, s: a
                                # plausibility check (wall-clock or unset stamps, a previous
                                # run), not a latency guard: in the closed loop at factor 10 on
                                # a loaded 2-core machine honest commands arrive up to 2.6 s
                                # (sim) after their stamp; the follower guards latency
    max_command_force: 100.0    # N; above = absurd, rejected (10x the 10 N thruster limit);
                                # below it, forces beyond the thruster limits saturate (physics)
    wait_for_command_publisher: false  # hold sim time at 0 until thrusters/command has a
                                       # publisher (the allocator) and /clock a subscriber,
                                       # both matched by DDS (at most 5 s after the graph
                                       # shows them)
    status_period: 10.0         # wall s between "achieved real-time factor" logs

    # --- the lake (thesis eq. 5.1-5.2 structure) ---------------------------------------------
    # delta = (delta_x, delta_y, delta_psi) in base_link, each Gaussian(std) truncated to
    # +-bound and held for disturbance_period. Project's values: a light chop that moves the
    # hull by a few cm (0.4 N is ~15 % of the drag at the 0.5 m/s cleaning speed).
    environment:
      current_velocity: [0.0, 0.0]    # mean water current (m/s); drag acts on velocity relative to it
      current_variation: [0.0, 0.0]   # slow sinusoidal swing amplitude (m/s)
      current_period: 300.0           # s
      wind_speed: 0.0                 # m/s; see sim_wind.yaml for the 5 m/s lake day
      wind_from_deg: 270.0            # deg, compass direction the wind blows FROM (270 = west wind)
      disturbance_std: [0.4, 0.4, 0.05]    # N, N, N m
      disturbance_bound: [1.2, 1.2, 0.15]  # N, N, N m (3 sigma)
      disturbance_period: 0.2              # s
      # Gusts: speed and direction each a first-order Gauss-Markov process about the mean
      # (spectrum 2 sigma^2 T / (1 + (omega T)^2)); 0 std = steady wind. See sim_gusty.yaml.
      gust_speed_std: 0.0             # m/s, >= 0 (e.g. 1.0 = 20 % turbulence in a 5 m/s wind)
      gust_time_constant: 8.0         # s, > 0 (integral length ~40 m / 5 m/s)
      gust_direction_std: 0.0         # rad, [0, pi/2]
      gust_direction_time_constant: 20.0  # s, > 0
      gust_sample_period: 0.1         # s, multiple of dt
      # Short waves (wind chop): periodic force along the wind direction + yaw moment.
      wave_force_amplitude: 0.0       # N, >= 0, peak of the summed components
      wave_moment_amplitude: 0.0      # N m, >= 0
      wave_frequencies: [0.6, 1.0, 1.6]  # Hz, each in [0.5, 2]

    # --- IMU: Pixhawk 6X (imu_link = base_link axes, at the centre of mass) -----------------
    imu:
      rate_hz: 100.0                  # output rate (the simulated stack: 25 Hz, oversample 4)
      oversample: 1                   # internal samples averaged per output (gyro, accel means)
      gyro_noise_std: 0.002           # rad/s per sample
      gyro_bias_std: 0.001            # rad/s, start-up bias per axis
      gyro_bias_walk: 0.0001          # rad/s/sqrt(s)
      accel_noise_std: 0.05           # m/s^2 per sample (hull vibration included)
      accel_bias_std: 0.02            # m/s^2
      accel_bias_walk: 0.001          # m/s^2/sqrt(s)
      roll_pitch_noise_std: 0.005     # rad, attitude estimate
      yaw_noise_std: 0.01             # rad, attitude estimate
      heading_bias_std: 0.0           # rad, constant heading offset (e.g. 0.03 for mag error)

    # --- RTK GPS: sigmas and status from usv_common.gnss (fixed 2 cm, float >= 10 cm) -------
    gps:
      rate_hz: 10.0
      mode: fixed                     # fixed | float | none
      hdop: 1.0
      float_intervals: []             # [start, end, start, end, ...] sim s of RTK float
      outages: []                     # [start, end, ...] sim s without fix (STATUS_NO_FIX)
      antenna_x: 0.0                  # lever arm in base_link (m); set the EKF's gps_lever_arm
      antenna_y: 0.0                  #   to the same values
      antenna_height: 0.3             # m above the water
      fixed_correlation_time: 0.0     # s, 0 = white
      float_correlation_time: 10.0    # s: float solutions wander

    # --- lidar: a Velodyne Puck flattened to one plane (sensor_msgs/LaserScan on scan) -------
    lidar:
      enabled: true                   # publish scan (with a mission_file: shore, islands, obstacles)
      rate_hz: 10.0                   # sim time
      range_min: 0.3                  # m
      range_max: 30.0                 # m; nothing within it = +inf (REP-117)
      angle_increment_deg: 0.5        # 720 beams over 360 deg, from -pi, base_link
      range_noise_std: 0.03           # m
      dropout_probability: 0.02       # a dropped beam is NaN
