"""True derivatives of the c172p at trim: plausible, exactly the XML's where the XML gives a constant,
and moved to the c.g. the way JSBSim moves them."""

from __future__ import annotations

import pytest

from durumi_fdi.validation.jsbsim_flight import JsbsimPlan, _new_fdm
from durumi_fdi.validation.jsbsim_truth import (
    equivalent_without_alphadot,
    snapshot,
    true_derivatives,
    true_derivatives_from_fdm,
)
from durumi_fdi.validation.jsbsim_xml import aircraft_xml, load_aero_model


@pytest.fixture(scope="module")
def trimmed():
    model = load_aero_model(aircraft_xml("c172p"))
    fdm = _new_fdm(JsbsimPlan(), 1)
    fdm.run_ic()
    fdm["propulsion/fuel_freeze"] = 1
    fdm["simulation/do_simple_trim"] = 1
    return fdm, model


def test_c172p_derivatives_at_cruise_trim_are_plausible(trimmed) -> None:
    fdm, model = trimmed
    td = true_derivatives_from_fdm(fdm, model)
    v = td.values
    assert 4.5 < v["CL_alpha"] < 5.5
    assert v["Cm_alpha"] < 0 and v["Cm_de"] < 0 and v["Cm_q"] < 0
    assert v["Cl_p"] < 0 and v["Cl_beta"] < 0 and v["Cl_da"] > 0
    assert v["Cn_beta"] > 0 and v["Cn_r"] < 0 and v["Cn_dr"] < 0 and v["CY_beta"] < 0
    assert 0.0 < td.trim["alpha"] < 0.09  # inside the linear segment of the CLwbh table
    assert td.trim["airspeed"] == pytest.approx(90 * 1852 / 3600, rel=1e-3)


def test_lift_slope_is_the_table_segment_slope_at_trim(trimmed) -> None:
    fdm, model = trimmed
    td = true_derivatives_from_fdm(fdm, model)
    assert td.values["CL_alpha"] == pytest.approx((0.73 - 0.25) / 0.09, rel=1e-6)  # CLwbh, 0..0.09 rad
    assert td.values["CL_de"] == pytest.approx(0.43, rel=1e-6)


def test_with_the_cg_at_the_aero_reference_point_the_xml_constants_come_back(trimmed) -> None:
    fdm, model = trimmed
    env = snapshot(fdm, model)
    env.update({"inertia/cg-x-in": model.aerorp_in[0], "inertia/cg-y-in": model.aerorp_in[1],
                "inertia/cg-z-in": model.aerorp_in[2],
                # with the surfaces at 0 the propwash term Cm_de de q_induced(u(alpha)) has no alpha slope
                "fcs/elevator-pos-rad": 0.0, "fcs/rudder-pos-rad": 0.0})
    td = true_derivatives(model, env)
    v = td.values
    induced = td.trim["qbar_induced_ratio"]
    assert induced > 1.1  # the propeller wash raises the tail's dynamic pressure in cruise
    assert v["Cm_alpha"] == pytest.approx(-1.8, rel=1e-6)
    assert v["Cm_q"] == pytest.approx(-12.4, rel=1e-6)
    assert v["Cm_alphadot"] == pytest.approx(-7.27, rel=1e-6)
    assert v["Cm_de"] == pytest.approx(-1.122 * induced, rel=1e-6)
    assert v["Cl_p"] == pytest.approx(-0.484, rel=1e-6)
    assert v["Cl_da"] == pytest.approx(0.229, rel=1e-6)
    assert v["Cn_r"] == pytest.approx(-0.0937, rel=1e-6)
    assert v["Cn_dr"] == pytest.approx(-0.043 * induced, rel=1e-6)
    assert v["Cl_beta"] == pytest.approx(-0.0322 / 0.349, rel=1e-6)


def test_the_real_cg_ahead_of_and_below_the_reference_point_adds_stability(trimmed) -> None:
    fdm, model = trimmed
    v = true_derivatives_from_fdm(fdm, model).values
    assert fdm["inertia/cg-x-in"] < model.aerorp_in[0]  # c.g. ahead of the aero reference point
    assert v["Cm_alpha"] < -1.8 - 0.05  # lift acting behind the c.g. adds nose-down moment
    assert v["Cl_beta"] < -0.0922 - 0.01  # side force acting above the c.g. adds dihedral effect


def test_folding_alpha_dot_moves_pitch_damping_by_cm_alphadot(trimmed) -> None:
    fdm, model = trimmed
    td = true_derivatives_from_fdm(fdm, model)
    v, eq = td.values, td.equivalent
    assert eq["Cm_q"] == pytest.approx(v["Cm_q"] + v["Cm_alphadot"], rel=0.02)
    assert abs(eq["Cm_alpha"]) < abs(v["Cm_alpha"])  # alpha-dot damping opposes part of the static term
    assert eq["Cl_p"] == v["Cl_p"] and eq["Cm_alphadot"] == 0.0
    no_dot = {**v, "Cm_alphadot": 0.0, "CL_alphadot": 0.0}
    env = snapshot(fdm, model)
    from durumi_fdi.validation.jsbsim_truth import derive

    assert equivalent_without_alphadot(no_dot, model, derive(env, model)) == no_dot
