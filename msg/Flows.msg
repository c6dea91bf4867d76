# Volume flows during a jump (m^3/s), with the paper's sign convention.
std_msgs/Header header
uint32 jump_id
float64 time                  # simulated time since the jump started (s)
float64 valve                 # q_v: valve to chamber-A side, positive towards the cylinder (m^3/s)
float64 accumulator           # q_c: positive when the accumulator gives oil, negative when it takes oil (m^3/s)
float64 chamber_a             # q_a = q_v + q_c, into chamber A (m^3/s)
float64 chamber_b             # q_b: out of chamber B towards the valve (m^3/s)
float64 gas_volume            # V_gas: accumulator gas volume (m^3)
