"""Divide by capability (issue 15, item 5): parts sized by each drone's work rate, the plan table's busy time,
the shared task's makespan and its lower bound."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from shapely import box
from shapely.geometry import LineString, Polygon

from flyaq.flight import DroneParams
from flyaq.geometry import registry
from flyaq.geometry.divide import divide, weighted_partition
from flyaq.geometry.types import PolygonZone
from flyaq.plantable import plan_table, task_makespans
from flyaq.planning.rates import balanced_weights, finish_bound, work_rate
from flyaq.simulate.synthetic import mixed_fleet_mission
from flyaq.transform import transform
from flyaq.workspace import Workspace

# an L-shaped field with a courtyard: a hole and a notch, so cuts must keep the parts connected around them
FIELD = Polygon([(0, 0), (300, 0), (300, 120), (180, 120), (180, 200), (0, 200)],
                [[(60, 60), (110, 60), (110, 110), (60, 110)]])


@pytest.mark.parametrize("weights", [[1.0, 2.0, 3.0, 4.0], [1.0, 1.0, 2.5], [3.0, 1.0], [1, 5, 1, 5, 1]])
def test_weighted_parts_are_connected_tile_the_area_and_follow_the_weights(weights):
    starts = np.array([[30.0 * i, -20.0, 0.0] for i in range(len(weights))])
    parts, cuts = weighted_partition(FIELD, weights, starts)
    assert len(parts) == len(weights) and len(cuts) == len(weights) - 1
    shares = np.asarray(weights) / np.sum(weights)
    for part, share in zip(parts, shares):
        assert part.geom_type == "Polygon" and part.is_valid  # one connected piece
        assert abs(part.area / FIELD.area - share) <= 0.01 * share
    union = shapely.union_all(parts)
    assert union.symmetric_difference(FIELD).area <= 1e-6 * FIELD.area
    assert abs(sum(p.area for p in parts) - FIELD.area) <= 1e-6 * FIELD.area  # no overlaps


def test_each_side_of_a_cut_goes_to_the_drones_on_that_side():
    # two drones west of a long field, two east: the first cut gives each pair its own side
    starts = np.array([[-50.0, 10.0, 0.0], [-50.0, 40.0, 0.0], [450.0, 10.0, 0.0], [450.0, 40.0, 0.0]])
    parts, _ = weighted_partition(box(0, 0, 400, 50), [1.0, 1.0, 2.0, 2.0], starts)
    assert all(p.centroid.x < 200.0 for p in parts[:2]) and all(p.centroid.x > 133.0 for p in parts[2:])
    assert round(parts[0].area + parts[1].area) == round(400 * 50 / 3)


def test_equal_weights_give_exactly_the_equal_division():
    zone = PolygonZone(FIELD, 20.0)
    starts = np.array([[0.0, -30.0, 0.0], [150.0, -30.0, 0.0], [320.0, 50.0, 0.0]])
    plain = divide(zone, starts, [], clearance=2.0, min_gap=6.0)
    equal = divide(zone, starts, [], clearance=2.0, min_gap=6.0, weights=[7.5, 7.5, 7.5])
    assert [p.area.wkt for p in equal.parts] == [p.area.wkt for p in plain.parts]
    assert equal.assignment == plain.assignment
    assert [[e.wkt for e in es] for es in equal.open_edges] == [[e.wkt for e in es] for es in plain.open_edges]


def test_a_line_is_split_by_the_weights_in_the_drones_order_along_it():
    line = LineString([(0, 0, 20), (200, 0, 20), (200, 100, 20)])
    starts = np.array([[210.0, 110.0, 0.0], [-10.0, 0.0, 0.0]])  # drone 0 near the end, drone 1 near the start
    r = divide(line, starts, [], clearance=2.0, weights=[1.0, 2.0])
    assert abs(r.parts[1].length - 200.0) < 1e-6 and abs(r.parts[0].length - 100.0) < 1e-6
    assert tuple(r.parts[1].coords[0]) == (0.0, 0.0, 20.0) and tuple(r.parts[0].coords[-1]) == (200.0, 100.0, 20.0)


@pytest.mark.parametrize("weights", [[1.0, 0.0], [1.0, float("nan")], [1.0, 2.0, 3.0]])
def test_bad_weights_are_refused(weights):
    with pytest.raises(ValueError, match="weights"):
        divide(PolygonZone(box(0, 0, 100, 50), 20.0), np.zeros((2, 3)), [], clearance=2.0, weights=weights)


def test_work_rates_come_from_the_flight_model():
    slow, fast = DroneParams(cruiseSpeed=5.0, acceleration=5.0), DroneParams(cruiseSpeed=10.0, acceleration=5.0)
    kw = dict(stops=True, share=40000.0, altitude=20.0)
    assert work_rate(fast, 40.0, 10.0, **kw) > 1.4 * work_rate(slow, 40.0, 5.0, **kw)
    # a 10 m photo grid: neither reaches its cruise speed between stops, so speed buys little
    assert work_rate(fast, 10.0, 10.0, **kw) < 1.25 * work_rate(slow, 10.0, 5.0, **kw)
    # fluid lanes (no photo stops) sweep faster than stop-and-go
    assert work_rate(slow, 40.0, 5.0, **{**kw, "stops": False}) > work_rate(slow, 40.0, 5.0, **kw)
    # a share that needs several batteries pays the swaps and the trips home
    short = DroneParams(cruiseSpeed=5.0, acceleration=5.0, endurance=300.0)
    assert work_rate(short, 40.0, 5.0, **kw, commute=200.0) < 0.8 * work_rate(slow, 40.0, 5.0, **kw)


def test_the_lower_bound_and_the_balanced_shares():
    assert finish_bound([2.0, 2.0], [10.0, 10.0], 100.0) == pytest.approx(35.0)  # W / sum r + approach
    assert finish_bound([1.0, 1.0], [0.0, 100.0], 50.0) == pytest.approx(50.0)  # the late drone is not needed
    shares = balanced_weights([1.0, 3.0], [10.0, 0.0], 40.0)
    assert shares == pytest.approx([2.5, 37.5])  # both done at 12.5 s


def _record_calls(name, accepts, calls):
    @registry.register("divide", name, accepts=accepts)
    def recording(zone, starts, obstacles, *, clearance, **options):
        calls.append(dict(options))
        return divide(zone, starts, obstacles, clearance=clearance, **options)
    return recording


def _mixed(tmp_path_factory, capture):
    ws = Workspace()
    root = tmp_path_factory.mktemp("mixed")
    src = root / "mission.xmi"
    ws.models.save(mixed_fleet_mission(ws, capture=capture), src)
    calls = []
    _record_calls("test-equal-only", {"min_gap"}, calls)
    plain = transform(ws, src, root / "equal", algorithms={"divide": "test-equal-only"})
    return transform(ws, src, root / "capability"), plain, calls


@pytest.fixture(scope="module")
def mixed(tmp_path_factory):
    """The mixed fleet (cruise 5, 5, 10, 10 m/s) planned with capability division and with equal areas, each
    photo taken hovering: issue 15's case, where a part's work is its points (its shape barely matters)."""
    return _mixed(tmp_path_factory, "hover")


@pytest.fixture(scope="module")
def mixed_in_flight(tmp_path_factory):
    """The same fleet taking its photos in flight (the default)."""
    return _mixed(tmp_path_factory, None)


def _sweep_ends(result):
    table, rows = plan_table(result)
    return {r.drone: [s for s in r.segments if s.task == "field" and s.phase == "task"][-1].end for r in rows}


def test_a_mixed_fleet_finishes_its_shared_task_together(mixed):
    capability, plain, _ = mixed
    ends = _sweep_ends(capability)
    assert max(ends.values()) <= 1.10 * min(ends.values()), ends
    parts = {n: p.area.area for n, p in zip(["d1", "d2", "d3", "d4"], capability.plan.divisions[0][3].parts)}
    assert min(parts["d3"], parts["d4"]) > max(parts["d1"], parts["d2"])  # the fast drones sweep more
    # the equal division leaves the fast drones idle while the slow ones finish
    assert max(_sweep_ends(plain).values()) > 1.10 * max(ends.values())


def test_a_mixed_fleet_taking_photos_in_flight_is_balanced_better_than_equal_areas(mixed_in_flight):
    # In flight a part's time depends on its shape: the scripts stop at every lane's end inside the zone and turn
    # outside it where the turnarounds fit, which are planned after Divide; the rates are measured before them, so
    # the balance is looser than hovering (measured: sweeps end 144.7-167.1 s, makespan +10.3 % over the bound).
    capability, plain, _ = mixed_in_flight
    ends = _sweep_ends(capability)
    assert max(ends.values()) <= 1.20 * min(ends.values()), ends
    assert max(_sweep_ends(plain).values()) > 1.10 * max(ends.values())
    (m,) = task_makespans(capability.plan, plan_table(capability)[1])
    assert m.bound <= m.makespan <= 1.15 * m.bound


def test_a_stage_without_weights_gets_todays_call(mixed):
    _, plain, calls = mixed
    assert calls and all(set(c) == {"min_gap"} for c in calls)
    areas = [p.area.area for p in plain.plan.divisions[0][3].parts]
    assert max(areas) - min(areas) <= 1e-6 * max(areas)


def test_the_plan_table_shows_busy_time_makespan_and_lower_bound(mixed):
    capability, plain, _ = mixed
    table, rows = plan_table(capability)
    assert [c.header for c in table.columns][-2:] == ["busy (s)", "tasks"]
    busy = list(table.columns[-2].cells)
    assert busy == [f"{r.time - r.waiting:,.0f}" for r in rows]
    (m,) = task_makespans(capability.plan, rows)
    assert m.task == "field" and m.work == pytest.approx(360.0 * 240.0, rel=1e-3)
    assert m.makespan == pytest.approx(max(_sweep_ends(capability).values()))
    assert m.bound <= m.makespan <= 1.10 * m.bound
    assert f"task field: makespan {m.makespan:,.0f} s, lower bound {m.bound:,.0f} s" in table.caption
    (p,) = task_makespans(plain.plan, plan_table(plain)[1])
    assert p.makespan > 1.10 * p.bound  # equal areas: far from what the fleet could do


def test_shares_the_stages_cannot_plan_fall_back_to_the_equal_division():
    from flyaq.errors import FlyaqError
    from flyaq.planning import plan_mission

    @registry.register("divide", "test-weights-refused", accepts={"min_gap", "weights"})
    def refuses_weights(zone, starts, obstacles, *, clearance, weights=None, **options):
        if weights is not None:
            raise FlyaqError("zone: no straight cut splits the free area among 4 drones by their work rates")
        return divide(zone, starts, obstacles, clearance=clearance, **options)

    ws = Workspace()
    plan = plan_mission(ws, mixed_fleet_mission(ws), algorithms={"divide": "test-weights-refused"})
    (_, names, _, result), = plan.divisions
    areas = [p.area.area for p in result.parts]
    assert names == ["d1", "d2", "d3", "d4"] and max(areas) - min(areas) <= 1e-6 * max(areas)
    assert result.rates is not None and len(result.rates) == 4  # measured on the equal parts, for the bound


def test_the_docstring_examples_hold():
    import doctest

    import flyaq.geometry.divide
    import flyaq.planning.rates

    for module in (flyaq.planning.rates, flyaq.geometry.divide):
        assert doctest.testmod(module).failed == 0
