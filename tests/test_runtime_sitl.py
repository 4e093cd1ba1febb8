"""End to end: a generated script flies the flyaq.sitl simulator (speeded up) through the whole QBL behaviour."""

from __future__ import annotations

import time

import pytest


sitl = pytest.importorskip("flyaq.sitl")


@pytest.mark.slow
def test_generated_script_flies_the_simulator(rig_factory):  # noqa: F811
    sim = sitl.Simulator([(44.0, 11.0, 0.0)], speedup=20.0, port_base=0).start()
    try:
        rig = rig_factory(connect=sim.endpoints[0], timeouts={"acceptance_radius_m": 2.0})
        rig.wait_log("state 4 ", timeout=120)
        assert rig.d2_out.send(["d1"], "done", "done_T0_d2", timeout=20) == []
        rig.wait_log("state 8 ", timeout=120)
        assert rig.gs.send_track("m_prime", drones=["d1"], timeout=20) == []
        assert rig.wait_exit(180) == 0, rig.log()[-3000:]
        ev = sim.events
        assert sum(1 for e in ev if e["type"] == "photo") >= 2
        assert any(e["type"] == "landed" for e in ev) or not sim.vehicles[0].state.armed
        assert [m["name"] for m in rig.gs.received("done")] == ["done_PGT_d1"]
        assert [m["name"] for m in rig.gs.received("report")] == ["hotspot"]
        assert "FAILSAFE" not in rig.log()
    finally:
        sim.stop()
        time.sleep(0.1)
