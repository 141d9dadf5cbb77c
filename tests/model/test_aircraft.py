"""Aircraft files: the shipped stand-in loads, bad files fail naming file and key, PWM maps are exposed."""

from __future__ import annotations

import math

import pytest

from durumi_fdi.errors import ConfigError
from durumi_fdi.model.aircraft import load_aircraft
from durumi_fdi.names import ACTUATORS

MINIMAL = """
name = "tiny"
[mass]
mass_kg = 2.0
Ixx_kgm2 = 0.1
Iyy_kgm2 = 0.2
Izz_kgm2 = 0.3
[geometry]
S_m2 = 0.5
b_m = 1.4
cbar_m = 0.35
"""


def test_durumi2_loads_with_every_part_the_simulator_needs():
    ac = load_aircraft("durumi2")
    ac.require_simulation_model()
    assert ac.name == "durumi2" and 20 <= ac.mass <= 30 and 4.0 <= ac.b <= 5.5
    assert set(ac.actuators) == set(ACTUATORS)
    assert all(math.isclose(s.max_rad, math.radians(25)) for s in ac.actuators.values())
    a = ac.aero
    # sign conventions of the aircraft file (elevator TE down +, da rolls right, rudder TE left +)
    assert a.Cm_de < 0 < a.CL_de and a.Cl_da > 0 and a.Cn_dr < 0 < a.CY_dr and a.Cm_alpha < 0 < a.Cn_beta
    assert 4.99 <= a.CL_alpha <= 5.75  # the paper's flight estimates of CL_alpha
    assert ac.sensors.rate_hz == 50.0 and ac.sensors.noise["q"] > 0
    assert len(ac.digest) == 64


def test_every_number_in_the_aircraft_file_carries_a_comment():
    text = load_aircraft("durumi2").path.read_text()
    bare = [ln for ln in text.splitlines()
            if "=" in ln and not ln.lstrip().startswith("#") and "#" not in ln
            and not ln.split("=")[1].strip().startswith('"')]
    # the repeated actuator blocks are documented once above them
    bare = [ln for ln in bare if ln.split("=")[0].strip() not in
            ("min_deg", "max_deg", "time_constant_s", "rate_limit_dps")]
    assert bare == []


def test_a_file_for_ingest_only_needs_mass_and_geometry_and_may_carry_pwm_maps(tmp_path):
    p = tmp_path / "tiny.toml"
    p.write_text(MINIMAL + """
[pwm.elevator_left]
neutral_us = 1500
deg_per_us = -0.09
channel = 2
[pwm.rudder_left]
neutral_us = 1520.0
deg_per_us = 0.08
""")
    ac = load_aircraft(p)
    assert ac.aero is None and ac.pwm["elevator_left"].deg_per_us == -0.09
    assert ac.pwm["elevator_left"].channel == 2 and ac.pwm["rudder_left"].channel is None
    with pytest.raises(ConfigError, match=r"tiny.toml.*cannot simulate.*aero"):
        ac.require_simulation_model()


@pytest.mark.parametrize(("extra", "key", "problem"), [
    ("[geometry2]\nx = 1\n", "'geometry2'", "unknown key"),
    ("[aero]\nCL0 = 0.1\n", "'aero.CL_alpha'", "missing"),
    ("[pwm.elevator_left]\nneutral_us = 1500\ndeg_per_us = 0\n", "'pwm.elevator_left.deg_per_us'", "must not be 0"),
    ("[pwm.flap]\nneutral_us = 1500\ndeg_per_us = 0.1\n", "'pwm.flap'", "unknown key"),
    ("[actuators.rudder_left]\nmin_deg = 5\nmax_deg = 25\ntime_constant_s = 0.02\nrate_limit_dps = 300\n",
     "'actuators.rudder_left.min_deg'", "bracket 0"),
])
def test_bad_input_is_one_error_naming_file_and_key(tmp_path, extra, key, problem):
    p = tmp_path / "bad.toml"
    p.write_text(MINIMAL + extra)
    with pytest.raises(ConfigError) as e:
        load_aircraft(p)
    assert "bad.toml" in e.value.message and key in e.value.message and problem in e.value.message


def test_missing_file_and_bad_toml_are_config_errors(tmp_path):
    with pytest.raises(ConfigError, match="cannot read aircraft file"):
        load_aircraft(tmp_path / "none.toml")
    (tmp_path / "x.toml").write_text("mass = [")
    with pytest.raises(ConfigError, match="not a valid TOML"):
        load_aircraft(tmp_path / "x.toml")
