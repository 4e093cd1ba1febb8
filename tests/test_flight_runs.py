"""Straight runs (flyaq.flight.runs): where the vehicle flies through waypoints at speed and where it brakes."""

from flyaq.flight.runs import inside_run, run_ends

LANE = [(0, 0, 20), (10, 0, 20), (20, 0, 20), (30, 0, 20)]


def test_a_lane_of_fluid_points_is_one_run_to_its_last_point():
    assert run_ends(LANE, [True] * 4, [5.0] * 4) == [0, 3, 3, 3]


def test_a_stop_inside_the_lane_ends_the_run_there():
    assert run_ends(LANE, [True, True, False, True], [5.0] * 4) == [0, 2, 2, 3]


def test_a_turn_beyond_the_tolerance_ends_the_run():
    bent = [(0, 0, 20), (10, 0, 20), (20, 1, 20), (30, 2, 20)]  # 5.7 degrees at point 1
    assert run_ends(bent, [True] * 4, [5.0] * 4) == [0, 1, 3, 3]


def test_a_slight_bend_within_two_degrees_stays_one_run():
    bent = [(0, 0, 20), (10, 0, 20), (20, 0.3, 20), (30, 0.6, 20)]  # 1.7 degrees
    assert run_ends(bent, [True] * 4, [5.0] * 4) == [0, 3, 3, 3]


def test_a_change_of_altitude_or_speed_ends_the_run():
    climbing = [(0, 0, 20), (10, 0, 20), (20, 0, 25), (30, 0, 25)]
    assert not inside_run(climbing, [True] * 4, [5.0] * 4, 1)
    assert not inside_run(LANE, [True] * 4, [5.0, 5.0, 8.0, 8.0], 1)


def test_a_repeated_point_has_no_bearing_and_is_not_passed_at_speed():
    repeated = [(0, 0, 20), (10, 0, 20), (10, 0, 20), (30, 0, 20)]
    assert run_ends(repeated, [True] * 4, [5.0] * 4) == [0, 1, 2, 3]
