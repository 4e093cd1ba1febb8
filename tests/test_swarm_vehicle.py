"""The swarm.json that transform writes tells each script what to set on its vehicle, real or simulated."""

import json

from helpers import EXAMPLES
from helpers.cli import run_cli


def test_transform_writes_each_drones_vehicle_parameters(tmp_path):
    out = tmp_path / "plan"
    r = run_cli("transform", EXAMPLES / "public_event" / "mission.xmi", "-o", out)
    assert r.returncode == 0, r.stderr
    swarm = json.loads((out / "swarm.json").read_text())
    mission = (out / "mission.xmi").read_text()
    assert 'cruiseSpeed="6.0"' in mission  # the example's model: 6 m/s, the rest the metamodel's defaults
    for drone in swarm["drones"]:
        vehicle = drone["vehicle"]
        assert vehicle["cruise_speed"] == 6.0 and vehicle["params"]["WPNAV_SPEED"] == 600.0
        assert vehicle["params"]["BATT_FS_LOW_ACT"] == 4  # SmartRTL or land: the return keeps out of the zones
        assert vehicle["reserve"] == 0.2
