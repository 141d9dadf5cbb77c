"""The generic CSV raw log: round trip, units, recoverable damage, and one clear error per bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from durumi_fdi.cli import main
from durumi_fdi.errors import LogFormatError
from durumi_fdi.logs import detect_format, read_log
from durumi_fdi.logs.csvlog import MAGIC, channel_fields, read_csv_log, write_csv_log


def _columns(n: int = 200, seed: int = 0) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    rng = np.random.default_rng(seed)
    cols = {f: rng.normal(scale=0.01, size=n) for fs in channel_fields().values() for f in fs
            if f not in ("qbar", "density")}
    cols["airspeed"] = 20 + cols["airspeed"]
    cols["down"] = -100 + cols["down"]
    return np.arange(n) * 0.02, cols


@pytest.fixture
def log(tmp_path):
    t, cols = _columns()
    return write_csv_log(tmp_path / "f.csv", t, cols, header={"aircraft": "durumi2"})


def _lines(path):
    return path.read_text().splitlines()


def _write(path, lines):
    path.write_text("\n".join(lines) + "\n")
    return path


def test_roundtrip_recovers_every_column_in_si(log):
    t, cols = _columns()
    fl = read_csv_log(log)
    assert fl.completeness() == "complete"
    assert np.allclose(fl.channel("/imu")["q"], cols["q"], rtol=1e-8)
    assert np.array_equal(fl.channel("/imu").time_ns, np.round(t * 1e9).astype(np.int64))
    air = fl.channel("/air_data")
    assert np.allclose(air["qbar"], 0.5 * air["density"] * air["airspeed"] ** 2)
    assert 1.20 < air["density"][0] < 1.225  # ISA at 100 m
    assert fl.metadata["source"]["header.aircraft"] == "durumi2"
    assert detect_format(log) == "csv"


def test_units_in_the_header_are_converted(tmp_path, log):
    lines = _lines(log)
    head = lines[2].replace("alpha[rad]", "alpha[deg]").replace("airspeed[m/s]", "airspeed[kt]")
    bad = _write(tmp_path / "u.csv", [*lines[:2], head, *lines[3:]])
    a, b = read_csv_log(log), read_csv_log(bad)
    assert np.allclose(b.channel("/air_data")["alpha"], np.deg2rad(a.channel("/air_data")["alpha"]))
    assert np.allclose(b.channel("/air_data")["airspeed"], a.channel("/air_data")["airspeed"] * 0.514444, rtol=1e-5)


def test_column_map_renames_a_foreign_log(tmp_path, log):
    lines = _lines(log)
    head = lines[2].replace("q[rad/s]", "pitch_rate[deg/s]")
    other = _write(tmp_path / "o.csv", [*lines[:2], head, *lines[3:]])
    cmap = tmp_path / "map.toml"
    cmap.write_text('[columns]\npitch_rate = "q[deg/s]"\n')
    fl = read_csv_log(other, column_map=cmap)
    assert np.allclose(fl.channel("/imu")["q"], np.deg2rad(read_csv_log(log).channel("/imu")["q"]))


@pytest.mark.parametrize(
    ("mutate", "match"),
    [
        (lambda ls: [ls[0], ls[1], ls[2].replace("r[rad/s],", ""), *[",".join(x.split(",")[:6] + x.split(",")[7:]) for x in ls[3:]]],
         r"line 3: missing column\(s\) \['r'\] of /imu"),
        (lambda ls: [*ls[:10], ls[10].replace(ls[10].split(",")[0] + ",", "0.0,", 1), *ls[11:]],
         r"line 11, column 'time': time goes backwards"),
        (lambda ls: [*ls[:3], *[",".join(["nan" if j == 5 and 20 <= i < 40 else v for j, v in enumerate(x.split(","))])
                                for i, x in enumerate(ls[3:])]], r"line 24, column 'q': run of 20 NaN samples"),
        (lambda ls: [ls[0], ls[1], ls[2].replace("alpha[rad]", "alpha[furlong]"), *ls[3:]],
         r"line 3, column 'alpha': unit 'furlong'.*unknown unit"),
        (lambda ls: [*ls[:3]], r"line 4: no data rows"),
        (lambda ls: [*ls[:50], ",".join(["5.0", *ls[50].split(",")[1:]]), *[",".join([f"{5.02 + 0.02 * i:.2f}", *x.split(",")[1:]]) for i, x in enumerate(ls[51:])]],
         r"line 51, column 'time': gap of"),
        (lambda ls: [*ls[:7], ls[7].replace(ls[7].split(",")[3], "abc", 1), *ls[8:]], r"line 8, column 'beta': not a number: 'abc'"),
    ],
    ids=["missing-column", "time-backwards", "nan-run", "unknown-unit", "empty", "gap", "not-a-number"],
)
def test_bad_input_gives_one_error_naming_file_place_and_problem(tmp_path, log, mutate, match):
    bad = _write(tmp_path / "bad.csv", mutate(_lines(log)))
    with pytest.raises(LogFormatError, match=match) as err:
        read_csv_log(bad)
    assert str(bad) in str(err.value)


def test_empty_file_is_an_error(tmp_path):
    p = tmp_path / "e.csv"
    p.write_text("")
    with pytest.raises(LogFormatError, match="empty file"):
        read_log(p, format="csv")


def test_truncated_last_line_is_recovered_and_flagged(tmp_path, log):
    text = log.read_text()
    cut = tmp_path / "cut.csv"
    cut.write_text(text[: len(text) - 40])
    fl = read_csv_log(cut)
    assert fl.completeness() == "recovered"
    assert "truncated last line" in fl.metadata["source"]["notes"]
    assert len(fl.channel("/imu")) == 199


def test_short_dropout_is_recovered_and_flagged(tmp_path, log):
    lines = _lines(log)
    dropped = _write(tmp_path / "d.csv", [*lines[:60], *lines[64:]])
    lines2 = [*lines[:3], *[",".join(["nan" if j == 5 and i == 30 else v for j, v in enumerate(x.split(","))])
                            for i, x in enumerate(lines[3:])]]
    nan1 = _write(tmp_path / "n.csv", lines2)
    a, b = read_csv_log(dropped), read_csv_log(nan1)
    assert a.completeness() == "recovered" and "dropout" in a.metadata["source"]["notes"]
    assert b.completeness() == "recovered" and len(b.channel("/imu")) == 199 and len(b.channel("/attitude")) == 200


def test_multirate_empty_cells_keep_each_channel_at_its_own_rate(tmp_path):
    t, cols = _columns(100)
    for k in ("north", "east", "down", "vn", "ve", "vd"):
        cols[k][1::5] = np.nan
        cols[k][2::5] = np.nan
        cols[k][3::5] = np.nan
        cols[k][4::5] = np.nan
    fl = read_csv_log(write_csv_log(tmp_path / "m.csv", t, cols))
    assert len(fl.channel("/position")) == 20 and len(fl.channel("/imu")) == 100
    assert fl.completeness() == "complete"


def test_truth_sidecar_becomes_truth_and_label_channels(tmp_path, log):
    side = log.with_name("f.truth.json")
    side.write_text(json.dumps({
        "format": "durumi-fdi truth 1", "condition": "ep5", "aircraft": "durumi2", "seed": 1,
        "faults": [{"actuator": "elevator_right", "kind": "stuck", "angle_rad": 0.0873, "loss_fraction": 0.0,
                    "onset_s": 2.0}],
        "true_derivatives": {"Cm_de": -1.2, "CL_alpha": 5.0, "Cm_alpha": -0.8, "Cl_p": -0.5},
        "effective_derivatives": {"Cm_de": -0.6}}))
    fl = read_csv_log(log)
    truth, labels = fl.channel("/truth"), fl.channel("/labels")
    assert list(labels["condition"]) == ["normal", "ep5"] and labels.time_ns[1] == 2_000_000_000
    after = truth.time_ns >= 2_000_000_000
    assert np.all(truth["elevator_right"][after] == 0.0873)
    assert np.all(truth["cm_de"][after] == -0.6) and np.all(truth["cm_de"][~after] == -1.2)
    assert fl.metadata["truth"]["surface"] == "elevator"


def test_cli_ingest_bad_input_exits_nonzero_with_one_line_and_no_output(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text(f"{MAGIC}\ntime[s],airspeed[m/s]\n0,1\n")
    out = tmp_path / "out.mcap"
    res = CliRunner().invoke(main, ["ingest", str(bad), "-o", str(out)])
    assert res.exit_code == 2
    assert res.output.count("durumi-fdi: error:") == 1 and str(bad) in res.output
    assert not out.exists() and list(tmp_path.iterdir()) == [bad]


def test_cli_ingest_json_and_output_passes_strict_readers(tmp_path, log, check_mcap):
    out = tmp_path / "f.mcap"
    res = CliRunner().invoke(main, ["ingest", str(log), "-o", str(out), "--json"])
    assert res.exit_code == 0, res.output
    summary = json.loads(res.stdout)
    assert summary["channels"]["/imu"]["messages"] == 200 and summary["completeness"] == "complete"
    assert all(r["ok"] for r in check_mcap(out))


# ---- issue 15: hostile CSV input gives one line naming file, place and problem (or is read) ------------


def _cli_error(tmp_path, bad):
    out = tmp_path / "out.mcap"
    res = CliRunner().invoke(main, ["ingest", str(bad), "-o", str(out)])
    assert res.exit_code == 2, res.output
    assert res.output.count("\n") == 1 and res.output.startswith(f"durumi-fdi: error: {bad}: "), res.output
    assert not out.exists()
    return res.output


def test_duplicated_column_name_is_one_error_naming_both_columns(tmp_path, log):
    lines = _lines(log)
    heads = lines[2].split(",")
    heads[5] = heads[4]
    bad = _write(tmp_path / "dup.csv", [*lines[:2], ",".join(heads), *lines[3:]])
    msg = _cli_error(tmp_path, bad)
    name = heads[4].partition("[")[0]
    assert f"line 3: column '{name}' appears twice in the header (columns 5 and 6)" in msg


def test_a_lone_quote_cell_is_not_a_number_on_its_line_not_the_rest_of_the_file(tmp_path, log):
    lines = _lines(log)
    row = lines[10].split(",")
    row[3] = '"'
    bad = _write(tmp_path / "quote.csv", [*lines[:10], ",".join(row), *lines[11:]])
    msg = _cli_error(tmp_path, bad)
    assert "line 11, column 'beta': not a number: '\"'" in msg and len(msg) < 300


def test_every_data_cell_empty_is_an_error_not_zero_messages(tmp_path, log):
    lines = _lines(log)
    n = len(lines[2].split(","))
    rows = [",".join([x.split(",")[0], *[""] * (n - 1)]) for x in lines[3:]]
    bad = _write(tmp_path / "empty.csv", [*lines[:3], *rows])
    msg = _cli_error(tmp_path, bad)
    assert "line 4: no usable samples for /air_data" in msg
    run = CliRunner().invoke(main, ["run", str(bad), "-o", str(tmp_path / "o")])
    assert run.exit_code == 2 and "no usable samples" in run.output


@pytest.mark.parametrize(("unit", "factor", "likely"), [("ms", 1.0, "s"), ("s", 1000.0, "ms"), ("us", 1.0, "s")])
def test_implausible_time_unit_is_refused_with_the_likely_unit(tmp_path, unit, factor, likely):
    t, cols = _columns()
    p = write_csv_log(tmp_path / "t.csv", t * factor, cols)
    lines = _lines(p)
    bad = _write(tmp_path / "t.csv", [lines[0], lines[1].replace("time[s]", f"time[{unit}]"), *lines[2:]])
    with pytest.raises(LogFormatError, match=rf"line 2, column 'time': implausible time unit '{unit}'.*"
                                             rf"it probably holds {likely}\b"):
        read_csv_log(bad)


def test_utf8_bom_is_accepted_and_sniffed(tmp_path, log):
    bom = tmp_path / "bom.csv"
    bom.write_bytes(b"\xef\xbb\xbf" + log.read_bytes())
    assert detect_format(bom) == "csv"
    a, b = read_csv_log(log), read_csv_log(bom)
    assert b.completeness() == "complete"
    assert np.array_equal(a.channel("/imu")["q"], b.channel("/imu")["q"])
    assert b.metadata["source"]["header.aircraft"] == "durumi2"


def test_a_canonical_column_without_unit_is_an_error_without_a_map(tmp_path, log):
    lines = _lines(log)
    bad = _write(tmp_path / "nounit.csv", [*lines[:2], lines[2].replace("alpha[rad]", "alpha"), *lines[3:]])
    with pytest.raises(LogFormatError, match=r"line 3: column 'alpha' has no unit in brackets, e.g. 'alpha\[rad\]'"):
        read_csv_log(bad)


def test_a_huge_damaged_cell_is_quoted_short_in_its_one_error_line(tmp_path, log):
    lines = _lines(log)
    row = lines[10].split(",")
    row[3] = "\x00" * 100_000  # a run of NULs, as a damaged disk block leaves in a cell
    bad = _write(tmp_path / "nul.csv", [*lines[:10], ",".join(row), *lines[11:]])
    msg = _cli_error(tmp_path, bad)
    assert "line 11, column 'beta': not a number: '\\x00" in msg and "(100000 characters)" in msg
    assert len(msg) < 300 and "\n" not in msg.strip()
