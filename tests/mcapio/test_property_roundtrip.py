"""Property: any set of channels (random message layouts, counts, time stamps, chunk sizes) round-trips
exactly, and the mcap library reads the very payloads the reference CDR encoder produces."""

from __future__ import annotations

import io

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader

from durumi_fdi.mcapio import cdr
from durumi_fdi.mcapio.chunks import OutChannel
from durumi_fdi.mcapio.filereader import read_mcap
from durumi_fdi.mcapio.filewriter import Topic, write_mcap
from durumi_fdi.mcapio.msgdef import PRIMITIVES, parse_msg

TYPES = sorted(set(PRIMITIVES) - {"bool", "byte", "char"}) + ["string"]
WORDS = np.array(["", "normal", "ep5rl10", "é", "a b", "x" * 40], dtype=object)

channel_spec = st.tuples(
    st.lists(st.sampled_from(TYPES), min_size=1, max_size=5),  # field types
    st.integers(0, 60),  # messages
    st.sampled_from(["regular", "random", "ties", "huge"]),  # time stamps
)


def _values(rng: np.random.Generator, ftype: str, n: int) -> np.ndarray:
    if ftype == "string":
        return WORDS[rng.integers(0, len(WORDS), n)]
    dt = np.dtype(PRIMITIVES[ftype])
    if dt.kind == "f":
        v = rng.normal(size=n).astype(dt)
        v[rng.random(n) < 0.1] = np.nan
        return v
    info = np.iinfo(dt)
    return rng.integers(info.min, info.max, n, dtype=dt, endpoint=True)


def _times(rng: np.random.Generator, kind: str, n: int) -> np.ndarray:
    if kind == "regular":
        return 1_000 + np.arange(n, dtype=np.int64) * 10_000_000
    if kind == "ties":
        return np.sort(rng.integers(0, 5, n)).astype(np.int64)
    hi = 2**63 - 1 if kind == "huge" else 10**12
    return np.sort(rng.integers(0, hi, n, dtype=np.int64))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(specs=st.lists(channel_spec, min_size=1, max_size=4), chunk_size=st.sampled_from([1, 64, 300, 4096, 1 << 20]),
       compression=st.sampled_from(["zstd", "lz4", ""]), seed=st.integers(0, 2**32 - 1))
def test_random_channel_sets_round_trip_exactly(specs, chunk_size, compression, seed):
    rng = np.random.default_rng(seed)
    topics, want = [], {}
    for cid, (types, n, time_kind) in enumerate(specs, 1):
        text = "".join(f"{ft} f{i}  # [1]\n" for i, ft in enumerate(types))
        msg = parse_msg(f"T{cid}", text)
        fields = {f"f{i}": _values(rng, ft, n) for i, ft in enumerate(types)}
        t = _times(rng, time_kind, n)
        payloads = None if msg.fixed else cdr.encode(msg, fields, n)
        topics.append(Topic(f"/t{cid}", OutChannel(cid, msg, t, fields, payloads)))
        want[f"/t{cid}"] = (msg, t, fields)
    out = io.BytesIO()
    write_mcap(out, topics, {"m": {"seed": str(seed)}}, {"a": ("text/plain", b"x" * (seed % 50))},
               profile="ros2", library="test", chunk_size=chunk_size, compression=compression)
    data = out.getvalue()

    got = read_mcap(data)
    assert got is not None
    assert list(got.channels) == list(want)
    for topic, (_msg, t, fields) in want.items():
        ch = got.channels[topic]
        np.testing.assert_array_equal(ch.time_ns, t)
        for k, v in fields.items():
            np.testing.assert_array_equal(ch[k], v)
            assert ch[k].dtype == v.dtype or v.dtype == object
    assert got.metadata == {"m": {"seed": str(seed)}} and got.attachments == {"a": b"x" * (seed % 50)}

    seen: dict[str, list] = {topic: [] for topic in want}
    for _s, channel, message in make_reader(io.BytesIO(data), validate_crcs=True).iter_messages(log_time_order=False):
        seen[channel.topic].append((message.log_time, message.data))
    for topic, (msg, t, fields) in want.items():
        assert seen[topic] == list(zip(t.tolist(), cdr.encode(msg, fields, len(t)), strict=True)), topic
