"""Our evaluation of the c172p aerodynamic XML reproduces JSBSim's own function outputs."""

from __future__ import annotations

import numpy as np
import pytest

from durumi_fdi.errors import ConfigError
from durumi_fdi.validation.jsbsim_flight import JsbsimPlan, _new_fdm
from durumi_fdi.validation.jsbsim_truth import check_against_jsbsim
from durumi_fdi.validation.jsbsim_xml import Table, aircraft_xml, load_aero_model


@pytest.fixture(scope="module")
def model():
    return load_aero_model(aircraft_xml("c172p"))


def test_the_c172p_model_has_all_six_axes_and_its_reference_geometry(model) -> None:
    assert set(model.axes) == {"DRAG", "SIDE", "LIFT", "ROLL", "PITCH", "YAW"}
    assert (model.wing_area_ft2, model.span_ft, model.chord_ft) == (174.0, 35.8, 4.9)
    assert model.aerorp_in == (43.2, 0.0, 59.4)
    assert "aero/alpha-rad" in model.inputs()


def test_evaluation_matches_jsbsim_at_trim_and_in_a_manoeuvre(model) -> None:
    fdm = _new_fdm(JsbsimPlan(), 1)
    fdm.run_ic()
    fdm["simulation/do_simple_trim"] = 1
    at_trim = check_against_jsbsim(fdm, model)
    fdm["fcs/elevator-cmd-norm"] = -0.15  # pull: alpha, q, alpha-dot and the stall-table row all move
    fdm["fcs/aileron-cmd-norm"] = 0.2
    fdm["fcs/rudder-cmd-norm"] = 0.2
    for _ in range(200):
        fdm.run()
    assert abs(fdm["velocities/q-aero-rad_sec"]) > 1e-3 and abs(fdm["velocities/p-aero-rad_sec"]) > 1e-3
    moving = check_against_jsbsim(fdm, model)
    for check in (at_trim, moving):
        assert max(check.values()) < 1e-9, check


def test_two_dimensional_table_interpolates_and_clamps() -> None:
    t = Table("x", np.array([0.0, 1.0]), np.array([[0.0, 10.0], [1.0, 11.0]]), "y", np.array([0.0, 1.0]))
    assert t({"x": 0.5, "y": 0.5}) == pytest.approx(5.5)
    assert t({"x": 2.0, "y": -1.0}) == pytest.approx(1.0)


def test_an_unsupported_function_element_names_file_and_function(tmp_path) -> None:
    bad = tmp_path / "bad.xml"
    bad.write_text("""<fdm_config><metrics><wingarea unit="FT2">1</wingarea><wingspan unit="FT">1</wingspan>
      <chord unit="FT">1</chord><location name="AERORP" unit="IN"><x>0</x><y>0</y><z>0</z></location></metrics>
      <aerodynamics><axis name="LIFT"><function name="aero/coefficient/X"><product><sin><v>1</v></sin>
      </product></function></axis></aerodynamics></fdm_config>""")
    with pytest.raises(ConfigError, match=r"bad\.xml: function aero/coefficient/X: unsupported .*<sin>"):
        load_aero_model(bad)
