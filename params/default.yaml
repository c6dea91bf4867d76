# hopper_actuator defaults: the paper's Table II with the 40 mL accumulator at its
# optimal precharge. ROS 2 parameter-file form, SI units throughout.
#   hopper_node --ros-args --params-file params/default.yaml
#   hopper_sim jump --params-file params/default.yaml
hopper_actuator:
  ros__parameters:
    supply_pressure: 21000000.0        # Pa (210 bar)
    tank_pressure: 0.0                 # Pa
    valve:
      rated_flow: 0.0005               # m^3/s (30 L/min) per metering edge
      rated_pressure_drop: 21000000.0  # Pa (210 bar)
    cylinder:
      piston_diameter: 0.025           # m
      rod_diameter: 0.016              # m
      stroke: 0.1                      # m
    load:
      mass: 200.0                      # kg
      viscous_friction: 1000.0         # N/(m/s)
    accumulator:
      enabled: true
      volume: 4.0e-5                   # m^3 (40 mL)
      precharge_pressure: 9230000.0    # Pa (92.3 bar)
      polytropic_index: 1.4            # adiabatic
    state_rate_hz: 1000.0              # Hz
    real_time_factor: 1.0              # 1 = real time, 0 = as fast as possible
