"""Speed of the recursive Fourier transform, batch and streaming, against a plain Python recursion.

8 signals, the paper's 50 frequencies. Baseline (measured in the same run): the paper's recursion written
per sample in plain Python, ``X[k][s] += x_i[s] * ph[k]; ph[k] *= exp(-j w_k dt)``. Batch: one call on a long
record (chunked matrix products). Streaming: the FCC's loop, one block of samples per re-solve interval
(1 s = 50 samples at 50 Hz) followed by a least-squares re-solve; also per-sample updates. Finally the whole
window estimator (both models' work for one 30 s window).

    .venv/bin/python benchmarks/bench_estimator.py [--samples 2000000]
"""

from __future__ import annotations

import argparse
import cmath
import time

import numpy as np

from durumi_fdi.estimate import lsq
from durumi_fdi.estimate.fourier import PAPER_FREQS_HZ, RecursiveFourier, finite_fourier

S = 8
DT = 0.02


def python_recursion(x: np.ndarray, freqs: np.ndarray, dt: float) -> list[list[complex]]:
    """The baseline: the paper's recursion, one sample at a time, in plain Python."""
    rot = [cmath.exp(-2j * cmath.pi * f * dt) for f in freqs]
    ph = [1.0 + 0j] * len(freqs)
    X = [[0j] * x.shape[1] for _ in freqs]
    for row in x.tolist():
        for k in range(len(freqs)):
            p = ph[k]
            Xk = X[k]
            for s, v in enumerate(row):
                Xk[s] += v * p
            ph[k] = p * rot[k]
    return X


def rate(fn, n: int, repeat: int = 3) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return n / best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--samples", type=int, default=2_000_000)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    f = PAPER_FREQS_HZ
    x_small = rng.normal(size=(2_000, S))
    x = rng.normal(size=(args.samples, S))

    base = rate(lambda: python_recursion(x_small, f, DT), len(x_small), repeat=1)
    ref = np.array(python_recursion(x_small, f, DT))
    assert np.allclose(finite_fourier(x_small, DT, f, "rectangle") / DT, ref, rtol=1e-9, atol=1e-9)

    batch = rate(lambda: finite_fourier(x, DT, f), len(x))

    block = 50
    n_stream = min(len(x), 500_000)

    def stream_blocks() -> None:
        rf = RecursiveFourier(f, DT, S)
        for i in range(0, n_stream, block):
            rf.update(x[i:i + block])

    stream = rate(lambda: stream_blocks(), n_stream)

    X5 = rng.normal(size=(50, 5)) + 1j * rng.normal(size=(50, 5))
    Y5 = X5 @ rng.normal(size=5) + 0.1 * (rng.normal(size=50) + 1j * rng.normal(size=50))
    leak = lsq.leakage_model(f, 1500, DT)

    def stream_with_solves() -> None:
        rf = RecursiveFourier(f, DT, S)
        for i in range(0, n_stream, block):
            rf.update(x[i:i + block])
            rf.transform()
            lsq.solve(X5, Y5, leak, f)

    stream_solve = rate(lambda: stream_with_solves(), n_stream, repeat=1)

    n_one = 20_000

    def per_sample() -> None:
        rf = RecursiveFourier(f, DT, S)
        for i in range(n_one):
            rf.update(x[i:i + 1])

    one = rate(per_sample, n_one, repeat=1)

    print(f"signals {S}, frequencies {len(f)}")
    print(f"baseline  plain Python per-sample recursion : {base / 1e3:10.1f} k samples/s")
    print(f"batch     finite_fourier ({len(x):,} samples)   : {batch / 1e6:10.2f} M samples/s   "
          f"ratio {batch / base:8.0f}x baseline")
    print(f"streaming blocks of {block} samples                : {stream / 1e6:10.2f} M samples/s   "
          f"ratio {stream / base:8.0f}x baseline")
    print(f"streaming blocks of {block} + a re-solve each       : {stream_solve / 1e3:10.1f} k samples/s   "
          f"ratio {stream_solve / base:8.0f}x baseline")
    print(f"streaming one sample per update              : {one / 1e3:10.1f} k samples/s   "
          f"ratio {one / base:8.1f}x baseline")
    _window_estimator()


def _window_estimator() -> None:
    """Whole-estimator cost for one 30 s, 50 Hz window (resampling excluded): batch and streaming."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "estimate"))
    from linear_fixture import GEOMETRY, Excitation, simulate

    from durumi_fdi.estimate.estimator import estimate_window
    from durumi_fdi.estimate.params import EstimateParams
    from durumi_fdi.estimate.signals import extract
    from durumi_fdi.estimate.streaming import stream_window
    from durumi_fdi.estimate.types import Window

    ff = simulate(1, 36, [Excitation("elevator", 4, 25, 0.035)])
    w = Window(ff.flight.start_ns + int(3e9), ff.flight.start_ns + int(33e9), "excitation", "elevator")
    sig = extract(ff.flight, w.start_ns, w.end_ns)
    p = EstimateParams()
    n = len(sig)
    b = rate(lambda: estimate_window(sig, w, GEOMETRY, p), n, repeat=5)
    s = rate(lambda: stream_window(sig, w, GEOMETRY, p), n, repeat=3)
    print(f"estimator one {n}-sample window, batch       : {1e3 * n / b:8.1f} ms  ({b / 1e3:.0f} k samples/s)")
    print(f"estimator one window, streaming (30 solves)  : {1e3 * n / s:8.1f} ms  ({s / 1e3:.0f} k samples/s)")


if __name__ == "__main__":
    main()
