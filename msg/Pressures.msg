# Hydraulic pressures during a jump, absolute pressure above tank reference (Pa).
std_msgs/Header header        # stamp: wall-clock publish time; frame_id: node name
uint32 jump_id                # counts jumps since the node started, from 1
float64 time                  # simulated time since the jump started (s)
float64 supply                # valve supply port p_s (Pa)
float64 chamber_a             # piston-side chamber p_a (Pa)
float64 chamber_b             # rod-side chamber p_b (Pa)
float64 gas                   # accumulator gas P_gas (Pa); equals chamber_a while the accumulator holds oil
float64 tank                  # valve return port p_t (Pa)
