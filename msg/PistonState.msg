# Piston and load state during a jump (SI units, REP 103).
uint8 PHASE_STANCE=0          # piston pushing the load
uint8 PHASE_FLIGHT=1          # load separated / airborne
uint8 PHASE_LANDING=2         # load back in contact after a flight

std_msgs/Header header
uint32 jump_id
float64 time                  # simulated time since the jump started (s)
float64 position              # piston displacement x_p from the retracted end (m)
float64 velocity              # piston/load velocity (m/s)
float64 acceleration          # load acceleration (m/s^2)
float64 force                 # hydraulic force F = p_a*A_p - p_b*alpha*A_p (N)
float64 power                 # hydraulic power delivered to the piston F*v (W)
float64 valve_opening         # normalised spool opening u in [-1, 1] acting on the leg (paper leg in flight: at most 0)
bool in_contact               # piston still pushing the load
uint8 phase                   # one of PHASE_*
float64 height                # load height above its start position (m)
