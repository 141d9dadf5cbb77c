# A window found by the segmenter: trimmed level flight or an excitation on a surface.
# One message per window, log time = window start.
int64 start_ns  # [ns] window start, log time
int64 end_ns  # [ns] window end (exclusive)
string kind  # trim | excitation
string surface  # none (trim), elevator, aileron, rudder, aileron+rudder, ...
float64 duration  # [s]
float64 airspeed_mean  # [m/s]
float64 airspeed_std  # [m/s]
float64 altitude_rate  # [m/s] mean climb rate, positive up
float64 roll_max  # [rad] largest |bank angle|
float64 pitch_std  # [rad] standard deviation of the pitch angle
float64 rate_rms  # [rad/s] RMS of the body rates
float64 heading_rate  # [rad/s] mean heading change per second
float64 excitation_rms  # [rad] in-band activity of the excited surface(s) (trim: the largest of all)
float64 excitation_peak  # [rad] largest band-passed command deviation from trim
float64 activity_elevator  # [rad] in-band activity of the commanded elevator (noise floor removed)
float64 activity_aileron  # [rad]
float64 activity_rudder  # [rad]
uint8 natural  # [1] 1: autopilot activity offered as an excitation (real logs), 0: designed input
