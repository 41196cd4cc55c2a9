# Parameters of every hoap3_walk node, for `hoap3-walk up` or `ros2 run hoap3_walk <node> --ros-args
# --params-file config/hoap3_walk.yaml`. Keys under /** match the nodes in any namespace.
/**/robot_sim:
  ros__parameters:
    use_sim_time: false        # robot_sim owns the clock
    physics_dt: 0.001          # s, the motor boards' 1 ms frame
    realtime_factor: 1.0       # 0 = as fast as the machine goes
    gui: false
    world_file: ""             # "" = the package's config/world.yaml, "none" = an empty floor
    fsr_noise_std: 0.05        # N
    imu:
      accel_noise_std: 0.05    # m/s^2
      gyro_noise_std: 0.005    # rad/s
    rates:
      joint_states: 100.0      # Hz of simulated time
      imu: 100.0
      foot_pressure: 100.0
      tracking: 100.0
      clock: 200.0
