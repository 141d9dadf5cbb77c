"""The aircraft and its simulation: what the pipeline is tested against.

- :mod:`~durumi_fdi.model.aircraft`: aircraft files (mass, geometry, derivatives, actuators, DAQ, PWM maps)
- :mod:`~durumi_fdi.model.atmosphere`: ISA
- :mod:`~durumi_fdi.model.aero`: the linear-in-derivatives coefficient model and split-surface mixing
- :mod:`~durumi_fdi.model.dynamics`: nonlinear 6-DOF equations (flat earth, body axes, quaternion), RK4
- :mod:`~durumi_fdi.model.linear`: dimensional derivatives and A, B of the paper's Eqs. 1-6
- :mod:`~durumi_fdi.model.trim`: steady level flight with faults; the Table 2 analogue
- :mod:`~durumi_fdi.model.faults`: stuck / loss-of-effectiveness faults, effective derivatives
- :mod:`~durumi_fdi.model.excitation`: doublet, 3-2-1-1, orthogonal multisines
- :mod:`~durumi_fdi.model.autopilot`, :mod:`~durumi_fdi.model.sensors`, :mod:`~durumi_fdi.model.turbulence`
- :mod:`~durumi_fdi.model.simulate`: one flight; :mod:`~durumi_fdi.model.campaign`: Table 1 campaigns
"""
