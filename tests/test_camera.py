"""Issue 16, item 1: photo tasks in the operator's terms (camera, GSD, front and side overlap).

The derivation against a hand computation, the checker's own footprint reading agreeing with it, the public event
planned from a GSD and overlaps and checked clean with the derived spacings in the plan table, every refusal one
line with exit status 2, and the paper's grid spacing path unchanged.
"""

import math
from types import SimpleNamespace as NS

import numpy as np
import pytest
from shapely import box

from helpers import EXAMPLES
from helpers.missions import Builder

from flyaq.camera import Camera, derive, survey_of
from flyaq.check.footprint import ground_cells
from flyaq.cli import main as cli_main
from flyaq.errors import FlyaqError
from flyaq.extensions import Sweep
from flyaq.geometry import registry
from flyaq.geometry.cover import cover
from flyaq.geometry.types import PolygonZone
from flyaq.studio.modeljson import class_schemas

def main(argv):
    """The command line in this process: its exit status (main exits when it completes)."""
    try:
        return cli_main(argv)
    except SystemExit as exc:
        return exc.code


CAM = dict(sensorWidth=13.2, sensorHeight=8.8, focalLength=8.8, imageWidth=5472, imageHeight=3648)


def test_gsd_gives_altitude_footprint_and_spacings_as_computed_by_hand():
    # H = GSD * f * W / sw = 0.02 m * 8.8 mm * 5472 / 13.2 mm = 72.96 m; footprint H * sw / f x H * sh / f
    s = derive(Camera(13.2, 8.8, 8.8, 5472, 3648), gsd_cm=2.0, front=75.0, side=65.0)
    assert s.altitude == pytest.approx(72.96)
    assert (s.across, s.along) == (pytest.approx(109.44), pytest.approx(72.96))
    assert s.lane_spacing == pytest.approx(109.44 * 0.35) and s.photo_spacing == pytest.approx(72.96 * 0.25)
    # an altitude instead of a GSD: the GSD it gives (half the altitude, half the GSD)
    assert derive(Camera(13.2, 8.8, 8.8, 5472, 3648), altitude=36.48, front=0.0, side=0.0).gsd_cm == \
        pytest.approx(1.0)


def test_a_pitched_gimbal_narrows_across_and_stretches_along_as_its_rays_meet_the_ground():
    # tilt 30 deg from nadir; half vertical field of view v = atan(4.4 / 8.8); the centre ray is H / cos(30) long
    t, v = math.radians(30.0), math.atan(0.5)
    s = derive(Camera(13.2, 8.8, 8.8, 5472, 3648, pitch=-60.0), gsd_cm=2.0, front=0.0, side=0.0)
    assert s.altitude == pytest.approx(72.96 * math.cos(t))
    assert s.along == pytest.approx(s.altitude * (math.tan(t + v) - math.tan(t - v)))
    assert s.across == pytest.approx(s.altitude * math.cos(v) / math.cos(t - v) * 1.5)
    # the checker's own reading (corner rays cut with the ground) gives the same cells, at every pitch
    for pitch in (-90.0, -75.0, -60.0, -40.0):
        mine = derive(Camera(13.2, 8.8, 8.8, 5472, 3648, pitch=pitch), gsd_cm=1.5, front=70.0, side=60.0)
        cam = NS(**CAM, mounting=NS(name="gimbal"), gimbalPitch=pitch)
        cells = ground_cells(cam, gsd_cm=1.5, altitude=None, front=70.0, side=60.0)
        assert (cells.across, cells.along, cells.altitude) == (pytest.approx(mine.lane_spacing),
                                                               pytest.approx(mine.photo_spacing),
                                                               pytest.approx(mine.altitude))


def test_cover_lays_photos_at_their_own_spacing_along_lanes_and_keeps_the_grid_call_unchanged():
    zone = PolygonZone(box(0, 0, 120, 60), 30.0)
    plain = cover([0, 0, 0], zone, 10.0)
    assert np.array_equal(plain, cover([0, 0, 0], zone, 10.0, photo_spacing=None))
    assert np.array_equal(plain, cover([0, 0, 0], zone, 10.0, photo_spacing=10.0))
    w = cover([0, 0, 0], zone, 20.0, photo_spacing=8.0)
    lanes = sorted(set(w[:, 1].round(6)))
    assert len(lanes) == 3 and np.all(np.diff(lanes) <= 20.0 + 1e-9)
    along = np.diff(np.sort(w[w[:, 1].round(6) == lanes[0], 0]))
    assert len(along) == 14 and np.all(along <= 8.0 + 1e-9)  # 120 m in 15 columns of 8 m
    assert "photo_spacing" in registry.registration("cover").accepts


# -- missions ------------------------------------------------------------------------------------------------------

def _survey_mission(ws, tmp_path, *, camera=CAM, ceiling=120.0, **features):
    b = Builder(ws)
    b.mission.safety.ceiling = ceiling
    if camera is not None:
        b.model.camera = b.mk("mml", "Camera", **camera)
    d1 = b.drone("d1", -60.0, 0.0)
    task = b.mk("monitoring", "PhotoGridTask", name="survey", zone=b.rect(0, -40, 120, 40), **features)
    task.action = b.photo()
    task.drones.append(d1)
    start, end = b.mk("mml", "InitialTask", name="start"), b.mk("mml", "FinalTask", name="end")
    b.mission.graph.tasks.extend([start, task, end])
    b.seq(start, task)
    b.seq(task, end)
    return b.save(tmp_path / "mission.xmi"), task


def test_a_survey_mission_is_planned_at_the_gsd_altitude_with_lanes_and_photos_apart(ws, tmp_path, capsys):
    path, task = _survey_mission(ws, tmp_path, gsd=1.0, frontOverlap=80.0, sideOverlap=60.0)
    spec = ws.task_spec(task)
    s = spec.survey
    assert spec.altitude == pytest.approx(36.48) and spec.strategy == Sweep(s.lane_spacing)
    assert spec.photo_spacing == pytest.approx(36.48 * 0.2) and s.lane_spacing == pytest.approx(54.72 * 0.4)
    assert main(["transform", str(path), "-o", str(tmp_path / "plan"), "--no-scripts"]) == 0
    out = capsys.readouterr().out
    assert "task survey: GSD 1.00 cm/px at 36.5 m, footprint 54.7 x 36.5 m, lane spacing 21.9 m (side 60 %), " \
           "photo spacing 7.3 m (front 80 %)" in " ".join(out.split())
    assert main(["check", str(tmp_path / "plan")]) == 0
    assert "coverage survey 100.0 %" in capsys.readouterr().out


REFUSALS = [
    (dict(gsd=4.0), {}, "its GSD of 4.00 cm/px needs 145.9 m, above the ceiling of 120.0 m (the finest GSD under it: "
                        "3.29 cm/px)"),
    (dict(gsd=0.05), {}, "its GSD of 0.05 cm/px needs 1.8 m, below the minimum safe altitude of 2.5 m"),
    (dict(gsd=1.0, frontOverlap=97.0), {}, "its front overlap 97 % is outside [0, 95] %"),
    (dict(gsd=1.0, sideOverlap=-5.0), {}, "its side overlap -5 % is outside [0, 95] %"),
    (dict(gsd=1.0), dict(mounting="gimbal", gimbalPitch=-10.0),
     "its camera's gimbal pitch -10 deg with a 53.1 deg vertical field of view sees the horizon"),
    (dict(gsd=1.0, altitude=30.0), {}, "gives both a GSD (1 cm/px) and an altitude (30 m)"),
    (dict(gsd=1.0, gridSize=10.0), {}, "gives both gridSize 10 m and gsd"),
    (dict(sideOverlap=60.0), None, "drone 'd1' has no camera in its model"),
]


@pytest.mark.parametrize("features, camera, message", REFUSALS,
                         ids=["ceiling", "floor", "front", "side", "gimbal", "gsd+altitude", "grid+gsd", "no-camera"])
def test_a_survey_the_mission_cannot_fly_is_refused_in_one_line(ws, tmp_path, capsys, features, camera, message):
    cam = None if camera is None else {**CAM, **camera}
    if cam and "mounting" in cam:
        cam["mounting"] = ws.models.mml.getEClassifier("CameraMounting").getEEnumLiteral(cam["mounting"])
    path, _ = _survey_mission(ws, tmp_path, camera=cam, **features)
    assert main(["transform", str(path), "-o", str(tmp_path / "plan")]) == 2
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.startswith("error: ")]
    assert len(lines) == 1 and "survey" in lines[0] and message in " ".join(err.split()), err
    assert "Traceback" not in err and not (tmp_path / "plan").exists()


def test_a_gsd_whose_altitude_lies_inside_an_obstacle_over_the_zone_is_refused_naming_it(ws, tmp_path, capsys):
    path, task = _survey_mission(ws, tmp_path, gsd=1.0)
    mission = task.eContainer().eContainer()
    hall = ws.models.create("mml", "Volume", base=Builder(ws).rect(-10, -50, 130, 50), height=50.0)
    mission.context.obstacles.append(ws.models.create("mml", "Obstacle", name="hall", volume=hall))
    ws.models.save(mission, path)
    assert main(["transform", str(path), "-o", str(tmp_path / "plan")]) == 2
    err = " ".join(capsys.readouterr().err.split())
    assert err.count("error: ") == 1 and "obstacle 'hall'" in err
    assert "(at 36.5 m, the altitude its GSD of 1.00 cm/px needs)" in err
    # 2 cm/px flies at 73 m, above the hall and its margin: planned
    task.gsd = 2.0
    ws.models.save(mission, path)
    assert main(["transform", str(path), "-o", str(tmp_path / "plan"), "--no-scripts"]) == 0


def test_the_public_event_in_the_cameras_terms_is_planned_and_checked_clean(ws, tmp_path, capsys):
    mission = ws.load_mission(EXAMPLES / "public_event" / "mission.xmi")
    mission.swarm.models[0].camera = ws.models.create("mml", "Camera", **CAM)
    tasks = {t.name: t for t in mission.graph.tasks}
    for name, features in (("PGT", dict(gsd=1.0, frontOverlap=75.0, sideOverlap=70.0)),
                           ("RT", dict(altitude=25.0, frontOverlap=60.0))):
        old = tasks[name]  # the same task without its grid attribute (set in the example)
        new = ws.models.create("monitoring", old.eClass.name, name=name, zone=old.zone, **features)
        new.drones.extend(list(old.drones))
        mission.graph.tasks.insert(list(mission.graph.tasks).index(old), new)
        for dep in mission.graph.dependencies:
            for ref in ("sources", "targets"):
                refs = getattr(dep, ref, None) if dep.eClass.findEStructuralFeature(ref) else None
                if refs is not None and old in refs:
                    refs.insert(list(refs).index(old), new)
                    refs.remove(old)
        mission.graph.tasks.remove(old)
    path = tmp_path / "mission.xmi"
    ws.models.save(mission, path)
    assert main(["transform", str(path), "-o", str(tmp_path / "plan"), "--no-scripts"]) == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "task PGT: GSD 1.00 cm/px at 36.5 m, footprint 54.7 x 36.5 m, lane spacing 16.4 m (side 70 %), photo " \
           "spacing 9.1 m (front 75 %)" in out
    assert "task RT: GSD 0.69 cm/px at 25.0 m, footprint 37.5 x 25.0 m, photo spacing 10.0 m (front 60 %)" in out
    assert main(["check", str(tmp_path / "plan")]) == 0
    out = capsys.readouterr().out
    assert "plan is safe" in out and "coverage PGT 100.0 %, RT 100.0 %" in out


def test_the_size_estimate_counts_a_surveys_photos_at_their_own_spacing(ws, tmp_path, capsys):
    # 120 x 80 m at lanes 21.9 m and photos 7.3 m apart: 9,600 / (21.888 * 7.296) = 60 waypoints (the lane
    # spacing alone would say 20)
    path, _ = _survey_mission(ws, tmp_path, gsd=1.0, frontOverlap=80.0, sideOverlap=60.0)
    assert main(["transform", str(path), "-o", str(tmp_path / "plan"), "--max-waypoints", "10"]) == 2
    assert "about 60 waypoints (task 'survey' 60)" in " ".join(capsys.readouterr().err.split())


def test_the_paper_grid_spacing_is_planned_as_before(ws):
    mission = ws.load_mission(EXAMPLES / "public_event" / "mission.xmi")
    for task in mission.graph.tasks:
        if task.eClass.name in ("PhotoGridTask", "RoadTask"):
            spec = ws.task_spec(task)
            assert survey_of(task) is None and spec.survey is None and spec.photo_spacing is None
            assert spec.strategy == Sweep(10.0 if task.name == "PGT" else 200.0) and spec.altitude == 25.0


def test_the_checker_judges_a_survey_by_the_footprint_of_its_own_mission_copy(ws, tmp_path, capsys):
    path, _ = _survey_mission(ws, tmp_path, gsd=1.0, frontOverlap=80.0, sideOverlap=60.0)
    plan = tmp_path / "plan"
    assert main(["transform", str(path), "-o", str(plan), "--no-scripts"]) == 0
    # the planner's numbers stay in the QBL; the mission copy asks for 1.2 cm/px (43.8 m): the checker's own
    # reading says the photos are not taken where that footprint would be
    copy = plan / "mission.xmi"
    text = copy.read_text()
    assert 'gsd="1.0"' in text
    copy.write_text(text.replace('gsd="1.0"', 'gsd="1.2"'))
    code = main(["check", str(plan)])
    out = " ".join(capsys.readouterr().out.split())
    assert code == 1 and "fly off the 43.8 m its GSD of 1.2 cm/px needs" in out, out
    # a side overlap of 90 % leaves cells of 5.5 m across the lanes, which the planned 21.9 m lanes do not tile
    copy.write_text(text.replace('sideOverlap="60.0"', 'sideOverlap="90.0"'))
    code = main(["check", str(plan)])
    out = " ".join(capsys.readouterr().out.split())
    assert code == 1 and "task survey: the 5.5 x 7.3 m cells of its waypoints cover" in out, out
    copy.write_text(text)
    assert main(["check", str(plan)]) == 0


def test_the_studio_forms_offer_the_camera_and_the_survey_attributes(ws):
    classes = class_schemas(ws)
    camera = {f["name"]: f for f in classes["mml!Camera"]["features"]}
    assert camera["focalLength"]["default"] == "8.8" and camera["imageWidth"]["python"] == "integer"
    assert camera["mounting"]["enum"] == ["nadir", "gimbal"]
    model = {f["name"]: f for f in classes["mml!DroneModel"]["features"]}
    assert model["camera"]["kind"] == "containment" and model["camera"]["classes"] == ["mml!Camera"]
    grid = {f["name"]: f for f in classes["monitoring!PhotoGridTask"]["features"]}
    assert grid["gsd"]["unsettable"] and grid["sideOverlap"]["default"] == "65.0"


def test_derive_refuses_what_no_camera_can_give():
    with pytest.raises(FlyaqError, match="GSD must be a positive"):
        derive(Camera(13.2, 8.8, 8.8, 5472, 3648), gsd_cm=0.0, front=0.0, side=0.0)
    with pytest.raises(FlyaqError, match="outside \\[-90, 0\\]"):
        derive(Camera(13.2, 8.8, 8.8, 5472, 3648, pitch=-120.0), gsd_cm=1.0, front=0.0, side=0.0)
