"""Damaged copies of the real logs through ingest and run: 0 hangs, 0 tracebacks, 0 raw logs changed, 0
impossible values written (see ``_fuzzcase``). The default suite runs a fixed derandomised sample; the
``slow`` sweep draws ten times more."""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import pytest
from _damage import ALFA_TOPICS, Damage, Seed, byte_damage, csv_value_damage, dataflash_damage, ulog_damage
from _fuzzcase import check_ingest, check_run
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

SAMPLE = {"derandomize": True, "deadline": None, "database": None, "print_blob": True,
          "suppress_health_check": [HealthCheck.too_slow, HealthCheck.data_too_large]}


def _copy(seed: Seed, damage: Damage, work: Path) -> Path:
    p = work / seed.path.name
    p.write_bytes(damage.apply(seed.raw, seed.layout))
    return p


def _alfa_copy(seed: Seed, topic: str, damage: Damage, work: Path) -> Path:
    folder = work / seed.path.name
    shutil.copytree(seed.path, folder)
    f = folder / f"{seed.path.name}-{topic}.csv"
    f.write_bytes(damage.apply(f.read_bytes()))
    return folder


def _both(log: Path, work: Path, run: bool) -> None:
    check_ingest(log, work / "ingest")
    if run:
        check_run(log, work / "run")


def _csv_columns(seed: Seed) -> int:
    head = next(ln for ln in seed.raw.decode().splitlines() if not ln.startswith("#"))
    return head.count(",") + 1


# -- PX4 ULog ------------------------------------------------------------------------------------------------

def _ulog(seed: Seed, damage: Damage, run: bool) -> None:
    with tempfile.TemporaryDirectory() as d:
        _both(_copy(seed, damage, Path(d)), Path(d), run)


@settings(max_examples=24, **SAMPLE)
@given(damage=ulog_damage(), run=st.booleans())
def test_damaged_ulog(ulog_seed, damage, run):
    _ulog(ulog_seed, damage, run)


@pytest.mark.slow
@settings(max_examples=300, **SAMPLE)
@given(damage=ulog_damage(), run=st.booleans(), quad=st.booleans())
def test_damaged_ulog_sweep(ulog_seed, quad_seed, damage, run, quad):
    _ulog(quad_seed if quad else ulog_seed, damage, run)


# -- ArduPilot DataFlash -------------------------------------------------------------------------------------

@settings(max_examples=80, **SAMPLE)
@given(damage=dataflash_damage())
def test_damaged_dataflash(df_seed, damage):
    with tempfile.TemporaryDirectory() as d:
        _both(_copy(df_seed, damage, Path(d)), Path(d), run=True)


@pytest.mark.slow
@settings(max_examples=1000, **SAMPLE)
@given(damage=dataflash_damage())
def test_damaged_dataflash_sweep(df_seed, damage):
    with tempfile.TemporaryDirectory() as d:
        _both(_copy(df_seed, damage, Path(d)), Path(d), run=True)


# -- the generic CSV of durumi-fdi simulate ------------------------------------------------------------------

def _csv(seed: Seed, damage: Damage, run: bool) -> None:
    with tempfile.TemporaryDirectory() as d:
        _both(_copy(seed, damage, Path(d)), Path(d), run)


@settings(max_examples=40, **SAMPLE)
@given(data=st.data(), run=st.booleans())
def test_csv_with_damaged_values(sim_seed, data, run):
    _csv(sim_seed, data.draw(csv_value_damage(_csv_columns(sim_seed))), run)


@pytest.mark.slow
@settings(max_examples=400, **SAMPLE)
@given(data=st.data(), run=st.booleans())
def test_csv_with_damaged_values_sweep(sim_seed, data, run):
    _csv(sim_seed, data.draw(csv_value_damage(_csv_columns(sim_seed))), run)


@settings(max_examples=30, **SAMPLE)
@given(damage=byte_damage())
def test_csv_with_damaged_bytes(sim_seed, damage):
    _csv(sim_seed, damage, run=False)


@pytest.mark.slow
@settings(max_examples=1500, **SAMPLE)
@given(damage=byte_damage())
def test_csv_with_damaged_bytes_sweep(sim_seed, damage):
    _csv(sim_seed, damage, run=False)


# -- ALFA sequences ------------------------------------------------------------------------------------------

def _alfa(seed: Seed, topic: str, damage: Damage, run: bool) -> None:
    with tempfile.TemporaryDirectory() as d:
        _both(_alfa_copy(seed, topic, damage, Path(d)), Path(d), run)


def _alfa_damage(topic: str) -> st.SearchStrategy[Damage]:
    return st.one_of(byte_damage(), csv_value_damage(6 if "airspeed" in topic else 12))


@settings(max_examples=12, **SAMPLE)
@given(data=st.data(), topic=st.sampled_from(ALFA_TOPICS), run=st.booleans())
def test_damaged_alfa(alfa_seed, data, topic, run):
    _alfa(alfa_seed, topic, data.draw(_alfa_damage(topic)), run)


@pytest.mark.slow
@settings(max_examples=600, **SAMPLE)
@given(data=st.data(), topic=st.sampled_from(ALFA_TOPICS), run=st.booleans())
def test_damaged_alfa_sweep(alfa_seed, data, topic, run):
    _alfa(alfa_seed, topic, data.draw(_alfa_damage(topic)), run)
