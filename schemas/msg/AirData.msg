# Air data. Angles from the body x axis; beta positive with wind from the right.
float64 airspeed  # [m/s] true airspeed
float64 alpha  # [rad] angle of attack
float64 beta  # [rad] sideslip angle
float64 qbar  # [Pa] dynamic pressure 0.5 rho V^2
float64 density  # [kg/m^3] air density
