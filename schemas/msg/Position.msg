# Position in a local NED frame whose origin is the first fix, and NED velocity.
float64 north  # [m]
float64 east  # [m]
float64 down  # [m]
float64 vn  # [m/s]
float64 ve  # [m/s]
float64 vd  # [m/s]
