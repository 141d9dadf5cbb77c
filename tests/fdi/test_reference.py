"""Reference library: built from labelled windows, JSON round trip, schema validation, clear errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from durumi_fdi.errors import ConfigError
from durumi_fdi.fdi.reference import Reference, build_reference, load_reference


def test_sets_features_and_trim_models(ref, synth):
    assert ref.decision_sets() == ["normal", "elevator", "elevator+rudder", "elevator_loss", "rudder"]
    assert set(ref.condition_sets()) == set(synth.CONDITIONS) - {"normal"}
    assert ref.sets["ep5"].stuck == {"elevator": pytest.approx(np.radians(5))}
    assert ref.sets["el30"].loss == {"elevator": 0.3}
    assert ref.sets["normal"].flights == 30 and ref.sets["normal"].windows == 60
    assert {"Cm_de", "Cm_alpha", "CL_alpha", "Cl_p", "Cn_dr", "Cl_da", "trim_elevator", "trim_rudder"} <= set(
        ref.features)
    cm = ref.features["Cm_de"]
    assert cm.edges.size == 9  # eight groups
    assert cm.membership["normal"].at(-1.0) > 0.5 and cm.membership["normal"].at(-0.5) == 0
    assert cm.membership["elevator"].at(-0.5) > 0.5
    assert ref.features["trim_elevator"].edges.size == 25
    assert ref.trim["elevator"].mean == pytest.approx(np.radians(-2.0), abs=np.radians(0.05))
    assert cm.stats["normal"].mean == pytest.approx(-1.0, abs=0.02)
    assert cm.stats["normal"].mean_se2 == pytest.approx(0.03 ** 2)


def test_round_trip(tmp_path, ref):
    path = ref.save(tmp_path / "ref.json")
    again = load_reference(path)
    a, b = again.to_json(), json.loads(path.read_text())
    assert a == b
    for name, feat in ref.features.items():
        for s, mf in feat.membership.items():
            np.testing.assert_array_equal(again.features[name].membership[s].mu, mf.mu)
    assert again.table().name == "mirror"
    assert again.decision_sets() == ref.decision_sets()


@pytest.mark.parametrize(("mutate", "message"), [
    (lambda d: d.pop("sets"), "missing key 'sets'"),
    (lambda d: d.update(version=2), "/version: not a valid reference file: must be 1, got 2"),
    (lambda d: d["features"]["Cm_de"]["membership"]["normal"].__setitem__(0, 1.5),
     r"/features/Cm_de/membership/normal/0"),
    (lambda d: d["features"]["Cm_de"]["membership"].__setitem__("nosuch", [0.0] * 8), "unknown set 'nosuch'"),
    (lambda d: d["features"]["Cm_de"]["edges"].pop(), "/features/Cm_de/edges: edges must be 9"),
    (lambda d: d["sets"]["ep5"].update(kind="weird"), "/sets/ep5/kind"),
    (lambda d: d.update(active_trim_table="nope"), "active_trim_table 'nope'"),
    (lambda d: d.update(colour="blue"), "unknown key 'colour'"),
])
def test_bad_reference_files_name_file_and_key(tmp_path, ref, mutate, message):
    doc = ref.to_json()
    mutate(doc)
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(doc))
    with pytest.raises(ConfigError, match=message) as e:
        load_reference(p)
    assert "bad.json" in e.value.message


def test_not_json_and_missing_file(tmp_path):
    p = tmp_path / "x.json"
    p.write_text("{nope")
    with pytest.raises(ConfigError, match=r"x\.json: line 1, column 2: not JSON"):
        load_reference(p)
    with pytest.raises(ConfigError, match="cannot read reference"):
        load_reference(tmp_path / "missing.json")


def test_reference_needs_normal_windows(synth):
    les, lts = synth.campaign(3, 1, conds=["ep5"])
    with pytest.raises(ConfigError, match="no normal"):
        build_reference(les, lts)


def test_small_sets_get_no_membership(synth):
    les, lts = synth.campaign(2, 1, conds=["normal", "ep5"])
    ref = build_reference(les, lts, min_count=3)
    assert ref.features == {} and any("no membership" in n for n in ref.notes)


def test_reference_schema_describes_what_we_write(ref):
    # every top-level key we write is declared (additionalProperties false), so this also guards drift
    from durumi_fdi.fdi.jsonschema_lite import validate
    from durumi_fdi.fdi.reference import reference_schema

    validate(ref.to_json(), reference_schema())
    assert isinstance(Reference.from_json(ref.to_json()), Reference)
