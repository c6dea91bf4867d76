# A jump request for the hopper_actuator node. An all-default message is the
# paper's jump: valve fully open from t = 0 until takeoff, current parameters.

uint8 MODE_MAX_EFFORT=0       # valve fully open until separation or stroke end
uint8 MODE_TARGET_VELOCITY=1  # reach takeoff velocity `target` (m/s)
uint8 MODE_TARGET_HEIGHT=2    # reach apex height `target` (m above takeoff), vertical leg

std_msgs/Header header
uint8 mode                    # one of MODE_*
float64 target                # m/s or m depending on mode; ignored for MODE_MAX_EFFORT
uint32 hops                   # number of hop cycles; 0 or 1 = a single jump
bool auto_precharge           # pick the optimal precharge for this motion before jumping
