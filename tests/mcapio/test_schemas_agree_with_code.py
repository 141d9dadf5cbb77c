"""Code and schemas/ agree: every declared topic has a valid definition, layouts are what CDR says."""

from __future__ import annotations

import numpy as np
from mcap_ros2._dynamic import generate_dynamic

from durumi_fdi import names
from durumi_fdi.mcapio import cdr
from durumi_fdi.mcapio.msgdef import load_msg, parse_msg
from durumi_fdi.resources import schemas_dir


def test_every_declared_topic_has_a_schema_file():
    for topic, type_name in names.TOPIC_TYPES.items():
        msg = load_msg(type_name)
        assert msg.fields, topic


def test_every_schema_file_parses_and_has_units_on_numeric_fields():
    files = sorted((schemas_dir() / "msg").glob("*.msg"))
    assert files
    for f in files:
        msg = parse_msg(f.stem, f.read_text(), str(f))
        for fd in msg.fields:
            if fd.type != "string":
                assert fd.unit, f"{f.name}: field {fd.name} has no [unit] comment"


def test_canonical_fields_have_si_units():
    si = {"m/s", "rad", "rad/s", "m/s^2", "Pa", "kg/m^3", "m", "1", "1/rad"}
    for topic in names.CANONICAL_TOPICS:
        for fd in load_msg(names.TOPIC_TYPES[topic]).fields:
            assert fd.unit in si, (topic, fd.name, fd.unit)


def test_numpy_encoding_matches_an_independent_cdr_decoder():
    """Our numpy fast path and mcap_ros2's own decoder read the same payload bytes identically."""
    for type_name in sorted(set(names.TOPIC_TYPES.values())):
        msg = load_msg(type_name)
        rng = np.random.default_rng(1)
        fields = {}
        for fd in msg.fields:
            if fd.type == "string":
                fields[fd.name] = np.array(["normal", "ep5rl10"], dtype=object)
            elif fd.type.startswith("float"):
                fields[fd.name] = rng.normal(size=2)
            else:
                fields[fd.name] = np.array([0, 1], dtype=np.uint8)
        payloads = cdr.encode(msg, fields, 2)
        decoder = generate_dynamic(msg.ros_name, msg.text)[msg.ros_name]
        for i, p in enumerate(payloads):
            obj = decoder(p)
            for fd in msg.fields:
                assert getattr(obj, fd.name) == fields[fd.name][i], (type_name, fd.name)
        back = cdr.decode(msg, payloads)
        for fd in msg.fields:
            assert list(back[fd.name]) == list(fields[fd.name])


def test_fixed_layout_pads_before_a_float64_after_a_uint8():
    msg = parse_msg("T", "uint8 a  # [1]\nfloat64 b  # [m]\n")
    dt = msg.dtype()
    assert dt.fields["a"][1] == 4 and dt.fields["b"][1] == 12 and dt.itemsize == 20
