# External valve command for control.source = external: the servo valve's signed spool
# opening, held until the next command (zero-order hold).
#
# header.stamp: the simulated time of the state this command answers (lock-step,
# control.lockstep = true: the node advances one step when the command for that step
# has arrived); any stamp in free-running mode.
std_msgs/Header header

# Normalised spool opening u in [-1, 1]: +1 fully open P->A, B->T (extend), 0 closed,
# -1 fully open A->T, P->B (retract). NaN, infinite or out-of-range values are refused
# and the last good opening stays.
float64 opening
