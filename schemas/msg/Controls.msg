# Surface deflections as commanded by the flight-control computer (not measured positions).
# Sign: trailing edge down positive for elevator and ailerons; rudder trailing edge left positive.
float64 elevator_left  # [rad]
float64 elevator_right  # [rad]
float64 aileron_left  # [rad]
float64 aileron_right  # [rad]
float64 rudder_left  # [rad]
float64 rudder_right  # [rad]
float64 throttle  # [1] 0 to 1
