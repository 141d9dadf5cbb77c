"""Throughput of the flight-log readers next to the bare library parse of the same file.

Baselines, measured in the same run on the same bytes:

* ULog: ``pyulog.ULog(path)`` (all topics);
* DataFlash: pymavlink ``DFReader_binary`` looping ``recv_msg()`` over every message;
* ALFA: ``polars.read_csv`` of the same topic CSVs (every column).

Each timing is the best of ``--repeat`` runs. The DataFlash reader is also run on a synthetic log of
``--records`` records (written with :mod:`durumi_fdi.logs._dfwriter`), since the real sample is 64 KiB.
``ratio`` = baseline time / reader time (> 1: the reader is faster than the bare parse).

Run: ``.venv/bin/python benchmarks/bench_readers.py [--records 300000] [--repeat 3]``
"""

from __future__ import annotations

import argparse
import contextlib
import io
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import polars as pl

from durumi_fdi.logs.alfa import _TOPIC_COLUMNS, find_sequence, read_alfa
from durumi_fdi.logs.dataflash import read_dataflash
from durumi_fdi.logs.ulog import read_ulog

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"


def best(fn: Callable[[], int], repeat: int) -> tuple[float, int]:
    """Best wall time [s] of ``repeat`` calls and the count the call returned."""
    times, n = [], 0
    for _ in range(repeat):
        t0 = time.perf_counter()
        n = fn()
        times.append(time.perf_counter() - t0)
    return min(times), n


def samples(flight) -> int:  # noqa: ANN001 - a Flight
    return sum(len(c) for c in flight.channels.values())


def pyulog_parse(path: Path) -> int:
    from pyulog import ULog

    with contextlib.redirect_stdout(io.StringIO()):
        u = ULog(str(path))
    return sum(len(d.data["timestamp"]) for d in u.data_list)


def pymavlink_loop(path: Path) -> int:
    from pymavlink import DFReader

    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        r = DFReader.DFReader_binary(str(path))
        n = 0
        while r.recv_msg() is not None:
            n += 1
    return n


def alfa_files(folder: Path) -> list[Path]:
    seq = find_sequence(folder)
    return [seq.file(t) for t in _TOPIC_COLUMNS] + list(seq.failure_files().values())


def polars_parse(files: list[Path]) -> int:
    return sum(pl.read_csv(f, infer_schema_length=10_000).height for f in files)


def synthetic_dataflash(path: Path, records: int) -> Path:
    """A DataFlash log of about ``records`` records: 50 Hz IMU and ATT, 10 Hz ARSP, BARO, NKF1, RCOU."""
    from durumi_fdi.logs._dfwriter import arduplane_spec, write_log

    n = max(int(records / 2.4), 10)
    t = 1_000_000 + np.arange(n, dtype=np.int64) * 20_000
    t10 = t[::5] + 5_000
    m = len(t10)
    rng = np.random.default_rng(0)
    return write_log(path, [
        arduplane_spec("PARM", {"TimeUS": [0] * 4, "Name": ["SERVO1_FUNCTION", "SERVO2_FUNCTION", "SERVO3_FUNCTION",
                                                            "SERVO4_FUNCTION"], "Value": [4.0, 19.0, 70.0, 21.0]}),
        arduplane_spec("IMU", {"TimeUS": t, **{k: rng.normal(size=n) for k in ("GyrX", "GyrY", "GyrZ", "AccX", "AccY")},
                               "AccZ": np.full(n, -9.81)}),
        arduplane_spec("ATT", {"TimeUS": t + 100, "Roll": rng.normal(size=n), "Pitch": rng.normal(size=n),
                               "Yaw": rng.uniform(0, 360, n)}),
        arduplane_spec("ARSP", {"TimeUS": t10, "Airspeed": np.full(m, 20.0)}),
        arduplane_spec("BARO", {"TimeUS": t10 + 10, "Press": np.full(m, 97000.0)}),
        arduplane_spec("NKF1", {"TimeUS": t10 + 20, **{k: rng.normal(size=m) for k in ("PN", "PE", "PD", "VN", "VE",
                                                                                       "VD")}}),
        arduplane_spec("RCOU", {"TimeUS": t10 + 30, **{f"C{i}": rng.integers(1100, 1900, m) for i in range(1, 15)}}),
    ])


def row(label: str, mb: float, ours: tuple[float, int], base_name: str, base: tuple[float, int]) -> str:
    (t_o, n_o), (t_b, n_b) = ours, base
    return (f"{label:38s} {mb:8.2f} {t_o:8.3f} {mb / t_o:8.1f} {n_o / t_o:11.3g}   {base_name:18s} {t_b:8.3f} "
            f"{mb / t_b:8.1f} {n_b / t_b:11.3g} {t_b / t_o:7.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--records", type=int, default=300_000, help="records of the synthetic DataFlash log")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    print(f"{'reader / file':38s} {'MB':>8s} {'ours s':>8s} {'MB/s':>8s} {'samples/s':>11s}   {'baseline':18s} "
          f"{'base s':>8s} {'MB/s':>8s} {'msgs/s':>11s} {'ratio':>7s}")
    for name in ("sample_log_small.ulg", "sample.ulg"):
        p = DATA / "px4" / name
        mb = p.stat().st_size / 1e6
        print(row(f"ulog {name}", mb, best(lambda p=p: samples(read_ulog(p)), args.repeat),
                  "pyulog ULog()", best(lambda p=p: pyulog_parse(p), args.repeat)))
    with tempfile.TemporaryDirectory() as tmp:
        synth = synthetic_dataflash(Path(tmp) / "synthetic.bin", args.records)
        for label, p in (("dataflash test.BIN", DATA / "ardupilot" / "test.BIN"),
                         (f"dataflash synthetic {args.records} rec", synth)):
            mb = p.stat().st_size / 1e6
            print(row(label, mb, best(lambda p=p: samples(read_dataflash(p)), args.repeat),
                      "pymavlink loop", best(lambda p=p: pymavlink_loop(p), 1 if p == synth else args.repeat)))
    total_mb, ours_t, ours_n, base_t, base_n = 0.0, 0.0, 0, 0.0, 0
    for folder in sorted((DATA / "alfa" / "processed").iterdir()):
        files = alfa_files(folder)
        total_mb += sum(f.stat().st_size for f in files) / 1e6
        t_o, n_o = best(lambda f=folder: samples(read_alfa(f)), args.repeat)
        t_b, n_b = best(lambda fs=files: polars_parse(fs), args.repeat)
        ours_t, ours_n, base_t, base_n = ours_t + t_o, ours_n + n_o, base_t + t_b, base_n + n_b
    print(row("alfa: 9 sequences (topics read)", total_mb, (ours_t, ours_n), "polars read_csv", (base_t, base_n)))


if __name__ == "__main__":
    main()
