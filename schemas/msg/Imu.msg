# Body rates and specific force, body axes x forward, y right, z down.
float64 p  # [rad/s] roll rate
float64 q  # [rad/s] pitch rate
float64 r  # [rad/s] yaw rate
float64 ax  # [m/s^2] specific force along x
float64 ay  # [m/s^2] specific force along y
float64 az  # [m/s^2] specific force along z (about -9.81 in level flight)
