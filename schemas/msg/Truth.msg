# Simulated flights only: what really happened, for validation.
float64 elevator_left  # [rad] actual surface position
float64 elevator_right  # [rad]
float64 aileron_left  # [rad]
float64 aileron_right  # [rad]
float64 rudder_left  # [rad]
float64 rudder_right  # [rad]
float64 cl_alpha  # [1/rad] true lift-curve slope CL_alpha
float64 cm_alpha  # [1/rad] true Cm_alpha
float64 cm_de  # [1/rad] true Cm_de referred to the commanded elevator
float64 croll_p  # [1] true roll damping Cl_p
uint8 fault_active  # [1] 1 once a fault is active
