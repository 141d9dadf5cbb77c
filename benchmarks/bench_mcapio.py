"""MCAP write and read throughput of durumi-fdi against the mcap library, on a canonical flight.

Flight: the five canonical channels (/air_data, /imu, /attitude, /controls, /position) at ``--rate`` Hz
plus a 0.1 Hz string channel (/labels), ``--minutes`` long.

Baselines, measured in the same run on the same messages:

- write: ``mcap.writer.Writer.add_message`` of the already encoded payloads (same 1 MiB chunks, zstd,
  chunk and data CRCs), i.e. the floor of any writer built on the library. durumi-fdi's figure includes
  encoding the payloads from the field columns.
- read: ``make_reader(..., validate_crcs=True).iter_messages()`` over the file durumi-fdi wrote, collecting
  each message's time and payload, i.e. the floor of any reader built on the library (the decode into
  columns is not counted). durumi-fdi's figure includes the decode, the data-section CRC and metadata.

Run: ``.venv/bin/python benchmarks/bench_mcapio.py [--minutes 60] [--rate 100] [--repeat 3]``
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from durumi_fdi import names
from durumi_fdi.flight import Channel, Flight
from durumi_fdi.mcapio import cdr, read_flight
from durumi_fdi.mcapio.msgdef import load_msg
from durumi_fdi.mcapio.write import write_stream


def make_flight(minutes: float, rate: float) -> Flight:
    n = int(minutes * 60 * rate)
    rng = np.random.default_rng(0)
    t = np.arange(n, dtype=np.int64) * int(1e9 / rate)
    f = Flight()
    for topic in names.CANONICAL_TOPICS:
        msg = load_msg(names.TOPIC_TYPES[topic])
        # quantised like sensor data, so it compresses roughly as real logs do
        f.add(Channel(topic, msg.name, t, {fd.name: np.round(rng.normal(scale=0.05, size=n), 4) for fd in msg.fields}))
    tl = t[:: int(10 * rate)]
    words = np.array(["normal"] * len(tl), dtype=object)
    f.add(Channel(names.LABELS, "Label", tl, {"condition": words, "surface": words,
                                             "stuck_angle": np.full(len(tl), np.nan),
                                             "fault_active": np.zeros(len(tl), dtype=np.uint8)}))
    f.metadata["source"] = {"format": "benchmark"}
    return f


def ours_write(path: Path, flight: Flight) -> float:
    t0 = time.perf_counter()
    with open(path, "wb") as fh:
        write_stream(fh, flight.channels.values(), flight.metadata, {})
    return time.perf_counter() - t0


def library_write(path: Path, flight: Flight) -> float:
    encoded = [(ch, load_msg(ch.type_name)) for ch in flight.channels.values()]
    encoded = [(ch, msg, cdr.encode(msg, ch.fields, len(ch))) for ch, msg in encoded]
    ids, times, payloads = [], [], []
    t0 = time.perf_counter()
    with open(path, "wb") as fh:
        w = Writer(fh, compression=CompressionType.ZSTD, enable_crcs=True, enable_data_crcs=True)
        w.start(profile="ros2")
        for ch, msg, p in encoded:
            cid = w.register_channel(ch.topic, "cdr", w.register_schema(msg.ros_name, "ros2msg", msg.text.encode()))
            ids.append(np.full(len(ch), cid))
            times.append(ch.time_ns)
            payloads.extend(p)
        cids, t = np.concatenate(ids), np.concatenate(times)
        order = np.argsort(t, kind="stable")
        for i, cid, ts in zip(order.tolist(), cids[order].tolist(), t[order].tolist(), strict=True):
            w.add_message(channel_id=cid, log_time=ts, data=payloads[i], publish_time=ts)
        for name, values in flight.metadata.items():
            w.add_metadata(name, values)
        w.finish()
    return time.perf_counter() - t0


def ours_read(path: Path) -> float:
    t0 = time.perf_counter()
    read_flight(path)
    return time.perf_counter() - t0


def library_read(path: Path) -> float:
    t0 = time.perf_counter()
    got: dict[int, tuple[list, list]] = {}
    with open(path, "rb") as fh:
        for _s, channel, message in make_reader(fh, validate_crcs=True).iter_messages(log_time_order=False):
            ts, data = got.setdefault(channel.id, ([], []))
            ts.append(message.log_time)
            data.append(message.data)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=60.0)
    ap.add_argument("--rate", type=float, default=100.0)
    ap.add_argument("--repeat", type=int, default=2, help="best of N runs of each (the machine may be shared)")
    args = ap.parse_args()
    flight = make_flight(args.minutes, args.rate)
    n = sum(len(c) for c in flight.channels.values())
    with tempfile.TemporaryDirectory() as d:
        ours, lib = Path(d) / "ours.mcap", Path(d) / "lib.mcap"
        w_ours = min(ours_write(ours, flight) for _ in range(args.repeat))
        w_lib = min(library_write(lib, flight) for _ in range(args.repeat))
        r_ours = min(ours_read(ours) for _ in range(args.repeat))
        r_lib = min(library_read(ours) for _ in range(args.repeat))
        size_ours, size_lib = ours.stat().st_size, lib.stat().st_size
    print(f"mcapio: {args.minutes:g} min at {args.rate:g} Hz, {len(flight.channels)} channels, {n} messages")
    print(f"  file size: durumi-fdi {size_ours / 1e6:.1f} MB, library {size_lib / 1e6:.1f} MB")
    print(f"  write  durumi-fdi {w_ours:6.2f} s = {n / w_ours / 1e6:5.2f} M msg/s | library add_message {w_lib:6.2f} s "
          f"= {n / w_lib / 1e6:5.2f} M msg/s | speed-up {w_lib / w_ours:4.1f}x")
    print(f"  read   durumi-fdi {r_ours:6.2f} s = {n / r_ours / 1e6:5.2f} M msg/s | library iter_messages "
          f"{r_lib:6.2f} s = {n / r_lib / 1e6:5.2f} M msg/s | speed-up {r_lib / r_ours:4.1f}x")


if __name__ == "__main__":
    main()
