# Similarity of one window's coefficient estimate to the normal set and to one fault set (paper Table 4),
# and that window's mixed similarities (Eq. 13) over all its coefficients. One message per
# (window, coefficient, fault set), at the window's end.
int64 window_start_ns  # [ns] window start, log time
int64 window_end_ns  # [ns] window end, log time
string coefficient  # display name, e.g. Cm_de
float64 value  # [1] the estimate (non-dimensional; per rad for derivatives)
float64 stderr  # [1] its standard error
string fault_set  # fault class of the reference, e.g. elevator, elevator+rudder
float64 s_normal  # [1] s(F_N, p)
float64 s_fault  # [1] s(p, F_F)
float64 mixed_normal  # [1] Eq. 13 over the window's coefficients, normal set
float64 mixed_fault  # [1] Eq. 13 over the window's coefficients, this fault set
