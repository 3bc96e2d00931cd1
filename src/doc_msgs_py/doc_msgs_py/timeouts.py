"""Wall-clock timeouts that several nodes must agree on (pure, no ROS)."""

# The sim_clock repeats t = 0 until every expected agent has reported, for at most this long
# (LockstepBarrier.start_timeout); the monitor waits as long for the roster, or the robots of a
# slow-starting host would be absent from the first scored tick.
START_TIMEOUT_S = 120.0
