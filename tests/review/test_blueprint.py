"""The default blueprint lays out what was logged, and reaches the file before the data."""

from __future__ import annotations

import re
import subprocess

import rerun.blueprint as rrb
from review_fixture import canonical_flight, log_to_rrd, result_flight, small_reference, with_schemas

from durumi_fdi.mcapio import write_flight
from durumi_fdi.review import default_blueprint, save_rrd
from durumi_fdi.review.blueprint import PRIMARY, split_primary
from durumi_fdi.review.session import rerun_executable, review_content


def _views(part) -> list:
    """Every view of a blueprint, depth first."""
    if isinstance(part, rrb.Blueprint):
        return _views(part.root_container)
    if isinstance(part, rrb.Container):
        return [v for c in part.contents for v in _views(c)]
    return [part]


def _tabs(bp: rrb.Blueprint) -> list[str]:
    def find(part):
        if isinstance(part, rrb.Tabs):
            return [c.name for c in part.contents]
        if isinstance(part, rrb.Container):
            return next((t for c in part.contents if (t := find(c))), [])
        return []

    return find(bp.root_container)


def test_the_probe_knows_exactly_what_log_flight_logs(tmp_path):
    flight, ref = result_flight(), small_reference()
    logged = log_to_rrd(flight, tmp_path / "f.rrd", reference=ref)
    probed = review_content(flight, ref)
    assert probed.entities == logged.content.entities
    assert probed == logged.content


def test_a_flight_with_results_gets_every_review_view():
    bp = default_blueprint(review_content(result_flight(), small_reference()))
    names = [v.name for v in _views(bp)]
    for want in ("Airspeed [m/s]", "Body rates [rad/s]", "Surfaces [rad]", "Throttle [1]", "Windows and decisions",
                 "Cm_de", "Cl_p", "Mixed similarity (Eq. 13)", "Cm_de similarity", "elevator trim monitor [rad]",
                 "Coefficient scatter", "Cm_de membership", "Events", "Flight"):
        assert want in names, want
    assert _tabs(bp) == ["Estimates", "Similarity", "Reference", "Flight"]


def test_a_bare_flight_gets_signals_only_and_no_empty_views():
    flight = canonical_flight(5.0)
    del flight.channels["/truth"]
    bp = default_blueprint(review_content(flight))
    names = [v.name for v in _views(bp)]
    assert "Cm_de" not in names and "Windows and decisions" not in names and "Coefficient scatter" not in names
    assert _tabs(bp) == ["Flight"]
    surfaces = next(v for v in _views(bp) if v.name == "Surfaces [rad]")
    assert all(str(e).startswith("/controls/") for e in surfaces.contents)


def test_primary_features_come_first_and_the_rest_go_to_more_tabs():
    first, rest = split_primary(["Cn_p", "Cm_de", "CY_beta", "trim_elevator", "CL_alpha"])
    assert first == ["Cm_de", "CL_alpha", "trim_elevator"] and rest == ["Cn_p", "CY_beta"]
    assert split_primary(["a", "b"]) == (["a", "b"], [])
    assert set(PRIMARY) >= {"Cm_de", "Cm_alpha", "CL_alpha"}  # the paper's three


def test_the_blueprint_precedes_the_data_in_the_file(tmp_path):
    mcap = write_flight(tmp_path / "f.mcap", with_schemas(result_flight()), stage="test")
    save_rrd([mcap], tmp_path / "f.rrd")
    out = subprocess.run([str(rerun_executable()), "rrd", "print", str(tmp_path / "f.rrd")], capture_output=True,
                         text=True, timeout=120).stdout
    entities = re.findall(r"^Chunk\(\S+\) with .* - (\S+) - data columns", out, flags=re.M)
    first_view = next(i for i, e in enumerate(entities) if e.startswith(("/view/", "/container/")))
    first_data = next(i for i, e in enumerate(entities) if e.startswith("/imu/"))
    assert first_view < first_data
