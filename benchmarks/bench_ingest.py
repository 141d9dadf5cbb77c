"""Ingest a 1-hour 100 Hz CSV flight; compare with the mcap library alone writing the same messages.

Baseline: the same payloads (already encoded) written by ``mcap.writer.Writer.add_message`` with the same
chunking and compression, i.e. the floor any MCAP writer built on the library pays. The figure is the
ratio ingest / baseline (aim: at most 1.5x).

Run: ``.venv/bin/python benchmarks/bench_ingest.py [--minutes 60] [--rate 100]``
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
from mcap.writer import CompressionType, Writer

from durumi_fdi.jobs.ingest import ingest_file
from durumi_fdi.logs.csvlog import channel_fields, write_csv_log
from durumi_fdi.mcapio import cdr, read_flight
from durumi_fdi.mcapio.msgdef import load_msg


def make_log(path: Path, minutes: float, rate: float) -> int:
    n = int(minutes * 60 * rate)
    rng = np.random.default_rng(0)
    cols = {f: rng.normal(scale=0.01, size=n) for fs in channel_fields().values() for f in fs
            if f not in ("qbar", "density")}
    cols["airspeed"] += 20.0
    cols["down"] -= 100.0
    write_csv_log(path, np.arange(n) / rate, cols, header={"aircraft": "durumi2"})
    return n


def baseline_write(path: Path, flight) -> float:
    """The mcap library alone: register the same schemas/channels, add the same encoded messages."""
    encoded = []
    for ch in flight.channels.values():
        msg = load_msg(ch.type_name)
        encoded.append((ch, msg, cdr.encode(msg, ch.fields, len(ch))))
    t0 = time.perf_counter()
    with open(path, "wb") as f:
        w = Writer(f, compression=CompressionType.ZSTD, enable_crcs=True, enable_data_crcs=True)
        w.start(profile="ros2")
        for ch, msg, payloads in encoded:
            sid = w.register_schema(msg.ros_name, "ros2msg", msg.text.encode())
            cid = w.register_channel(ch.topic, "cdr", sid)
            for ts, data in zip(ch.time_ns.tolist(), payloads, strict=True):
                w.add_message(channel_id=cid, log_time=ts, data=data, publish_time=ts)
        w.finish()
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=60.0)
    ap.add_argument("--rate", type=float, default=100.0)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        log = Path(d) / "flight.csv"
        n = make_log(log, args.minutes, args.rate)
        t0 = time.perf_counter()
        ingest_file(log, Path(d) / "flight.mcap")
        t_ingest = time.perf_counter() - t0
        flight = read_flight(Path(d) / "flight.mcap", attachments=False)
        msgs = sum(len(c) for c in flight.channels.values())
        t_base = baseline_write(Path(d) / "baseline.mcap", flight)
    print(f"ingest: {args.minutes:g} min at {args.rate:g} Hz = {n} rows, {msgs} messages")
    print(f"  durumi-fdi ingest (CSV parse + units + encode + write): {t_ingest:7.2f} s")
    print(f"  baseline: mcap library add_message of the same payloads: {t_base:7.2f} s")
    print(f"  ratio ingest / baseline = {t_ingest / t_base:.2f}x  (aim <= 1.5x)")


if __name__ == "__main__":
    main()
