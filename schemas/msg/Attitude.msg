# Euler angles of the body axes relative to NED (3-2-1 sequence).
float64 roll  # [rad]
float64 pitch  # [rad]
float64 yaw  # [rad] heading, from north towards east
