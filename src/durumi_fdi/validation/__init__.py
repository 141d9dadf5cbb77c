"""Independent validation of the estimator on flights flown by another engine (JSBSim).

:mod:`~durumi_fdi.validation.jsbsim_truth` reads the aerodynamic model of a JSBSim aircraft from its XML
and evaluates its true stability and control derivatives at a trim point;
:mod:`~durumi_fdi.validation.jsbsim_flight` flies that aircraft in JSBSim and writes our generic CSV raw
log plus a truth sidecar; :mod:`~durumi_fdi.validation.compare` runs ingest, segment and estimate on
those logs and measures the errors; :mod:`~durumi_fdi.validation.report` writes
``docs/validation-jsbsim.md``. JSBSim (``pip install jsbsim``) is only needed here.
"""
