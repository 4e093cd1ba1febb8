"""The sorties' battery estimate costs each distinct stop-to-stop step once: the result must be the very floats the
flight model gives for the whole path walked step by step (a plan must not change with the speed-up)."""

import numpy as np
import pytest

from flyaq.flight import Step, step_costs
from flyaq.flight.params import DroneParams
from flyaq.planning.rates import sweep_seconds
from flyaq.planning.sorties import path_cost, stop_costs


def _lawnmower():
    # a ground start, two lanes of equal spacing (repeated steps), a touch-down and take-off mid-way, a landing
    lane = np.column_stack([np.arange(0.0, 200.0, 20.0), np.zeros(10), np.full(10, 30.0)])
    back = lane[::-1] + [0.0, 25.0, 0.0]
    return np.vstack([[[0.0, 0.0, 0.0]], lane, back, [[back[-1, 0], 25.0, 0.0]], back, [[back[-1, 0], 25.0, 0.0]]])


@pytest.mark.parametrize("speed", [0.0, 3.0])
def teststop_costs_equal_the_flight_model_walked_in_order(speed):
    params = DroneParams()
    steps = [Step("TakeOff", climb=30.0)]
    steps += [Step("GoTo", horizontal=20.0, bearing=90.0, altitude=30.0, speed=speed)] * 9
    steps += [Step("GoTo", horizontal=25.0, bearing=0.0, climb=-30.0, altitude=30.0, speed=speed),
              Step("TakeOff", climb=30.0)]
    steps += [Step("GoTo", horizontal=20.0, bearing=270.0, altitude=30.0, speed=speed)] * 9
    steps += [Step("Land", altitude=30.0)]
    assert stop_costs(params, steps) == step_costs(params, steps)


def test_path_cost_of_a_cover_path_is_the_sum_of_its_steps_in_order():
    params = DroneParams()
    pts = _lawnmower()
    seconds, energy = path_cost(params, pts, land=True, speed=4.0)
    # the same path walked by the flight model with no step shared: a drone stopping at every point
    whole = path_cost(params, pts, land=True, speed=4.0, fluid=True, stops=np.ones(len(pts), bool))
    assert (seconds, energy) == whole
    assert seconds > 0.0 and 0.0 < energy < 1.0


def test_sweep_rate_seconds_of_a_stopping_sweep_are_the_flight_model_walked_in_order():
    params = DroneParams()
    pts = _lawnmower()[1:21]  # the two lanes, airborne
    walked = path_cost(params, pts, speed=4.0, fluid=True, stops=np.ones(len(pts), bool))
    assert sweep_seconds(params, pts, 4.0, stops=True) == walked
