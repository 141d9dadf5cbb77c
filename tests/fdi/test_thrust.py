"""Thrust monitor: an engine failure is its own class, on real ALFA flights (throttle cut) and on simulated ones
(thrust lost under a commanded throttle); nothing on healthy or stuck-surface flights; causal; JSON model."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from durumi_fdi import names
from durumi_fdi.errors import ConfigError, StageError
from durumi_fdi.fdi.thrust import (
    REGRESSORS,
    THROTTLE_CUT,
    THRUST_DEFICIT,
    HealthyPart,
    ThrustModel,
    deficit_limit,
    fit_thrust_model,
    gumbel_limit,
    thrust_monitor,
)
from durumi_fdi.flight import Flight
from durumi_fdi.logs.alfa import read_alfa
from durumi_fdi.logs.csvlog import read_csv_log, write_csv_log
from durumi_fdi.model.aircraft import SensorSpec, load_aircraft
from durumi_fdi.model.autopilot import Gains
from durumi_fdi.model.excitation import Excitation
from durumi_fdi.model.faults import Fault
from durumi_fdi.model.simulate import FlightPlan, simulate_flight

S = 1_000_000_000
#: The healthy part of a fault flight ends this long before its labelled onset (fitting only).
GUARD_NS = S


def _onset(fl: Flight) -> tuple[int | None, str]:
    lab = fl.channel(names.LABELS)
    active = np.asarray(lab["fault_active"]).astype(bool)
    if not active.any():
        return None, "none"
    i = int(np.argmax(active))
    return int(lab.time_ns[i]), str(lab["surface"][i])


def _part(name: str, fl: Flight, onset: int | None) -> HealthyPart:
    return HealthyPart(name, fl, None if onset is None else onset - GUARD_NS)


def _cut(fl: Flight, t_ns: int) -> Flight:
    return Flight({k: c.slice_time(c.time_ns[0] if len(c) else 0, t_ns + 1) for k, c in fl.channels.items()},
                  dict(fl.metadata))


@pytest.fixture(scope="module")
def alfa(shared_data):
    out = []
    for d in sorted((shared_data / "alfa" / "processed").iterdir()):
        fl = read_alfa(d)
        out.append((d.name, fl, *_onset(fl)))
    return out


@pytest.fixture(scope="module")
def alfa_loo(alfa):
    """Each flight judged by a model fitted on the other flights' healthy parts."""
    results = {}
    for name, fl, _on, _surf in alfa:
        model = fit_thrust_model([_part(n, f, o) for n, f, o, _ in alfa if n != name])
        assert name not in model.flights
        results[name] = (model, thrust_monitor(fl, model))
    return results


def test_every_alfa_engine_failure_is_a_throttle_cut_alarm_after_its_onset(alfa, alfa_loo):
    engines = [(n, on) for n, _fl, on, surf in alfa if surf == "engine"]
    assert len(engines) == 4
    delays = []
    for name, onset in engines:
        first = alfa_loo[name][1].first_alarm()
        assert first is not None and first.target == "engine" and first.kind == THROTTLE_CUT, name
        assert onset <= first.time_ns < onset + int(1.5 * S), name
        assert first.start_ns < first.time_ns
        delays.append((first.time_ns - onset) / S)
    assert np.mean(delays) < 1.0


def test_no_engine_alarm_on_no_failure_flights_before_any_onset_or_on_surface_faults(alfa, alfa_loo):
    for name, _fl, onset, surf in alfa:
        mon = alfa_loo[name][1]
        if surf != "engine":
            assert mon.alarms == [], (name, [a.detail for a in mon.alarms])
        else:
            assert all(a.time_ns >= onset for a in mon.alarms), name
        assert mon.cut_status == "used"


def test_without_the_autopilots_targets_the_cut_evidence_is_not_used_and_says_so(alfa, alfa_loo):
    name, fl, _on, _ = next(x for x in alfa if x[3] == "engine")
    mon = thrust_monitor(fl.without([names.AUTOPILOT_TARGETS]), alfa_loo[name][0])
    assert mon.cut_status.startswith("not used: no autopilot targets")
    assert all(a.kind == THRUST_DEFICIT for a in mon.alarms)


def test_a_log_cut_at_t_gives_the_same_series_and_alarms_up_to_t(alfa, alfa_loo):
    name, fl, onset, _ = next(x for x in alfa if x[3] == "engine")
    model, full = alfa_loo[name]
    for t in (onset - 20 * S, onset + S // 2, onset + 3 * S):
        part = thrust_monitor(_cut(fl, t), model)
        n = len(part.time_ns)
        assert np.array_equal(part.time_ns, full.time_ns[:n])
        assert np.allclose(part.drop, full.drop[:n], equal_nan=True, rtol=0, atol=1e-12)
        assert np.allclose(part.cut.depth, full.cut.depth[: len(part.cut.depth)], equal_nan=True)
        assert part.alarms == [a for a in full.alarms if a.time_ns <= t]


def test_the_model_round_trips_through_plain_json(alfa, alfa_loo):
    name, fl, *_ = alfa[0]
    model = alfa_loo[name][0]
    text = json.dumps(model.to_json(), allow_nan=False)
    back = ThrustModel.from_json(json.loads(text))
    assert back.to_json() == model.to_json()
    assert thrust_monitor(fl, back).alarms == thrust_monitor(fl, model).alarms
    assert len(model.coefficients) == len(REGRESSORS) and model.drop_limit < 0 < model.cut_limit
    with pytest.raises(ConfigError, match="not a thrust model"):
        ThrustModel.from_json({**model.to_json(), "regressors": ["1"]})


def test_too_few_healthy_flights_is_an_error(alfa):
    with pytest.raises(StageError, match="at least 4 healthy flights"):
        fit_thrust_model([_part(n, f, o) for n, f, o, _ in alfa[:3]])


def test_limits_follow_the_stated_false_alarm_rule():
    ext = [0.1, 0.12, 0.15, 0.09, 0.2]
    assert gumbel_limit(ext, 0.001) > gumbel_limit(ext, 0.01) > max(ext)
    assert gumbel_limit([0.3, 0.3, 0.3], 0.001) == 0.3  # never inside the extremes seen


# --- simulator ----------------------------------------------------------------------------------------------

@dataclasses.dataclass
class Sim:
    fly: object
    model: ThrustModel


def _flier(folder, starts: tuple[float, float], duration: float):
    """``fly(faults, seed, turbulence)``: a simulated card flight (elevator input, then aileron + rudder, 10 s
    each from ``starts``) as its CSV log read back."""
    ac = load_aircraft("durumi2")
    exc = (Excitation(("elevator",), "multisine", starts[0], 10.0, (2.0,)),
           Excitation(("aileron", "rudder"), "multisine", starts[1], 10.0, (3.0, 3.0)))

    def fly(faults=(), seed=0, turbulence="light"):
        plan = FlightPlan(condition="x", duration=duration, faults=tuple(faults), excitations=exc,
                          turbulence=turbulence, sensors=SensorSpec(), gains=Gains(speed_priority=True))
        f = simulate_flight(plan, ac, seed)
        name = f"f{seed}_{turbulence}.csv"
        return read_csv_log(write_csv_log(folder / name, f.time_s, f.columns, f.units, header=f.header))

    return fly


def _sim(folder, starts: tuple[float, float], duration: float) -> Sim:
    fly = _flier(folder, starts, duration)
    return Sim(fly, fit_thrust_model([HealthyPart(f"h{s}", fly(seed=s)) for s in range(100, 106)]))


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    """50-s simulated flights, and a model fitted on six healthy ones."""
    return _sim(tmp_path_factory.mktemp("sim"), (5.0, 17.0), 50.0)


@pytest.mark.parametrize("loss", [1.0, 0.5])
def test_a_simulated_engine_failure_is_a_thrust_deficit_alarm_soon_after_onset(sim, loss):
    fl = sim.fly([Fault("engine", "engine_failure", loss_fraction=loss, onset_s=35.0)], seed=7)
    mon = thrust_monitor(fl, sim.model)
    assert mon.cut_status.startswith("not used")  # no autopilot targets in the simulator's log
    first = mon.first_alarm()
    assert first is not None and first.kind == THRUST_DEFICIT and first.target == "engine"
    assert 35 * S <= first.time_ns < int(36.5 * S)
    assert first.value < first.limit < 0
    # the throttle the FCC commands stays high while the energy rate falls
    thr = fl.channel(names.CONTROLS)["throttle"]
    assert thr[fl.channel(names.CONTROLS).time_ns > 40 * S].min() > 0.5
    after = (mon.time_ns > 37 * S) & np.isfinite(mon.energy_rate)
    before = (mon.time_ns > 28 * S) & (mon.time_ns < 35 * S) & np.isfinite(mon.energy_rate)
    assert np.mean(mon.energy_rate[after]) < np.mean(mon.energy_rate[before]) - 5.0


@pytest.mark.parametrize("fault", [Fault("elevator_right", "stuck", math.radians(-10.0), onset_s=35.0),
                                   Fault("aileron_left", "stuck", math.radians(5.0), onset_s=35.0)])
def test_no_engine_alarm_on_a_simulated_stuck_surface_or_healthy_flight(sim, fault):
    for fl in (sim.fly([fault], seed=8), sim.fly(seed=9)):
        assert thrust_monitor(fl, sim.model).alarms == []


def test_the_deficit_limit_is_never_closer_to_zero_than_min_drop(sim):
    from durumi_fdi.fdi.monitor_params import ThrustParams

    tight = dataclasses.replace(sim.model, drop_limit=-0.01)  # a model fitted on too uniform flights
    p = ThrustParams()
    assert deficit_limit(tight, p) == -p.min_drop
    assert deficit_limit(dataclasses.replace(sim.model, drop_limit=-1.5), p) == -1.5
    assert deficit_limit(dataclasses.replace(sim.model, drop_limit=None), p) is None
    fl = sim.fly(seed=9)
    assert thrust_monitor(fl, tight).drop_limit == -p.min_drop
    assert all(a.limit == -p.min_drop for a in thrust_monitor(fl, tight).alarms)


@pytest.fixture(scope="module")
def card90(tmp_path_factory):
    """90-s flights of a card (elevator input at 15 s, lateral at 50 s) and a model fitted on six in light air."""
    return _sim(tmp_path_factory.mktemp("card90"), (15.0, 50.0), 90.0)


def test_in_rough_air_the_deficit_limit_widens_and_an_engine_failure_still_alarms(card90):
    """The model was fitted in light air; moderate air scatters the residual more (fdi/thrust_air.py)."""
    model = card90.model
    assert model.air_base is not None and model.air_base > 0
    calm = thrust_monitor(card90.fly(seed=21), model)
    rough = thrust_monitor(card90.fly(seed=21, turbulence="moderate"), model)
    assert np.median(calm.air_scale) < 1.2 < 1.5 < np.median(rough.air_scale)
    assert calm.alarms == [] and rough.alarms == []
    loss = card90.fly([Fault("engine", "engine_failure", loss_fraction=0.5, onset_s=70.0)], seed=21,
                      turbulence="moderate")
    first = thrust_monitor(loss, model).first_alarm()
    assert first is not None and first.kind == THRUST_DEFICIT and 70 * S <= first.time_ns < 72 * S
    assert "rough air" in first.detail and first.limit < deficit_limit(model, model.params)


def test_a_model_stored_without_the_short_means_judges_without_the_rough_air_rule(card90):
    from durumi_fdi.fdi.thrust import fit_from_data, training_data

    data = [training_data(card90.fly(seed=s), np.iinfo(np.int64).max) for s in range(100, 104)]
    old = [{k: v for k, v in d.items() if k not in ("s", "s_t")} for d in data]
    assert fit_from_data(data).air_base is not None and fit_from_data(old).air_base is None
    assert fit_from_data(data).drop_limit == fit_from_data(old).drop_limit  # the scale only widens it
    rough = thrust_monitor(card90.fly(seed=21, turbulence="moderate"), fit_from_data(old))
    assert np.all(rough.air_scale == 1.0)

