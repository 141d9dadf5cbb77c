"""Frequency-domain equation-error estimation of stability and control derivatives (paper Sec. 2.1)."""
