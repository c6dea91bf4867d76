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
      coulomb_friction: 0.0            # N, seal friction: 0 with stribeck_friction 0 = off
      stribeck_friction: 0.0           # N, breakaway force above Coulomb
      stribeck_velocity: 0.01          # m/s
      friction_smoothing_velocity: 0.001  # m/s, tanh(v/v_eps) through v = 0
    load:
      mass: 200.0                      # kg
      viscous_friction: 1000.0         # N/(m/s)
    accumulator:
      enabled: true
      volume: 4.0e-5                   # m^3 (40 mL)
      precharge_pressure: 9230000.0    # Pa (92.3 bar)
      polytropic_index: 1.4            # adiabatic
      thermal_time_constant: 0.0       # s, gas-to-shell heat exchange: 0 = off (adiabatic)
      gas_temperature: 293.15          # K, precharge and shell temperature
    # Effects beyond the paper's equations (docs/physics.md, "Fidelity"), all off: with every
    # *.enabled false the paper's incompressible model runs unchanged. The values are
    # the physical defaults used once an effect is switched on.
    fidelity:
      compressibility:
        enabled: false
        bulk_modulus: 1400000000.0     # Pa (1.4 GPa), air-free mineral oil
        air_fraction: 0.0              # - entrained air at atmospheric pressure
        air_polytropic_index: 1.4      # -
      dead_volume_a: 2.0e-6            # m^3 (2 mL) chamber A at x = 0 with passage
      dead_volume_b: 2.0e-6            # m^3 (2 mL) chamber B at the stroke end
      line_volume: 1.0e-6              # m^3 (1 mL) line to the accumulator
      spool:
        enabled: false
        natural_frequency: 150.0       # Hz
        damping_ratio: 0.7             # -
      accumulator_throttle:
        enabled: false
        rated_flow: 0.0005             # m^3/s (30 L/min) ...
        rated_pressure_drop: 500000.0  # Pa (5 bar) ... at this drop
      leakage:
        enabled: false
        coefficient: 1.0e-13           # m^3/(s*Pa)
    leg:
      orientation: horizontal          # horizontal (the paper) or vertical (hopping leg)
      gravity: 9.80665                 # m/s^2, vertical only
      landing_extension: 0.08          # m, leg extension set during flight
      reposition_opening: 1.0          # valve opening used to retract the leg in flight
      foot_mass: 0.5                   # kg, piston + rod + foot (compressible model only)
      position_gain: 200.0             # 1/m, flight position loop (compressible model only)
      rest_velocity: 0.05              # m/s, a slower takeoff ends at rest, not in a hop (0 = off)
    state_rate_hz: 1000.0              # Hz
    real_time_factor: 1.0              # 1 = real time, 0 = as fast as possible
    joint_state_rate_hz: 100.0         # Hz, /joint_states and /tf
    feedback_rate_hz: 50.0             # Hz (wall clock), ~/hop action feedback
    diagnostics:
      rated_pressure: 35000000.0       # Pa, component rating /diagnostics compares with
    record:
      path: ""                         # rosbag2 bag directory to record to; "" = off
      split_per_jump: false            # true: one bag per jump under record.path
      max_bag_size: 0.0                # B, split into DIR_1.mcap, ... at this size; 0 = no split
      max_bag_duration: 0.0            # s, split after this long; 0 = no split
      sync: false                      # true: fsync at every flush (power loss)
    control:
      source: internal                 # internal (jump controller) or external (~/valve_command)
      command_timeout: 0.05            # s of simulated time without a command: valve closes
      lockstep: false                  # true: /clock, one step per valve command
      lockstep_timeout: 1.0            # s of wall time to wait for a step's command
