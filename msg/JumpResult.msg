# Outcome of one jump command (one per hop of a hop sequence). success=false answers a
# refused command;
# `message` then says why, and the numeric fields are zero.
std_msgs/Header header
uint32 jump_id                # 0 for a refused command
bool success
string message                # reason when refused; summary when done
string end_reason             # "separation", "stroke_end" or "valve_cutoff" (target modes); empty when refused
float64 takeoff_velocity      # load velocity at separation / stroke end (m/s)
float64 kinetic_energy        # 0.5*m*v^2 at takeoff (J)
float64 supply_energy         # integral of p_s*q_v (J)
float64 energy_residual       # energy balance error of the integration (J)
float64 work_amplification    # kinetic energy / the same jump without accumulator (-)
float64 separation_time       # s since the jump started
float64 separation_position   # m of piston travel
float64 peak_power            # W
float64 precharge_pressure    # accumulator precharge P0 used (Pa)
float64 accumulator_volume    # accumulator volume V0 used (m^3)
bool accumulator_enabled
float64 peak_chamber_a_pressure  # Pa
float64 peak_chamber_b_pressure  # Pa
float64 peak_gas_pressure        # Pa
uint32 sample_count           # samples published on each state stream
uint8 mode                    # the command's mode (JumpCommand.MODE_*)
float64 target                # the command's target (m/s or m)
uint32 hop                    # 1-based hop of a hop sequence (1 for a single jump)
uint32 hops                   # hops the command asked for
float64 apex_height           # m above the takeoff point (vertical leg; 0 horizontal)
float64 peak_landing_force    # N during the landing after this hop (0 without landing)
float64 landing_energy_recovered  # J put back into the accumulator by that landing
