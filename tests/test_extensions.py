"""Extensions: entry-point discovery, most-specific dispatch, and the solar extension outside the package."""

import subprocess
import sys
from pathlib import Path

import pytest

from flyaq.errors import FlyaqError
from flyaq.extensions import ENTRY_POINT_GROUP, MavCommand, Report, Search, Sweep, discover
from flyaq.validate import validate_mission
from flyaq.workspace import Workspace

ROOT = Path(__file__).resolve().parent.parent
SOLAR = ROOT / "examples" / "extensions" / "solar"

CHILD_ECORE = """<?xml version="1.0" encoding="UTF-8"?>
<ecore:EPackage xmi:version="2.0" xmlns:xmi="http://www.omg.org/XMI"
    xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xmlns:ecore="http://www.eclipse.org/emf/2002/Ecore"
    name="oblique" nsURI="http://flyaq.org/test/oblique/1.0" nsPrefix="oblique">
  <eClassifiers xsi:type="ecore:EClass" name="ObliquePhotoGridTask"
      eSuperTypes="http://flyaq.org/mml/monitoring/1.0#//PhotoGridTask">
    <eStructuralFeatures xsi:type="ecore:EAttribute" name="tilt"
        eType="ecore:EDataType http://www.eclipse.org/emf/2002/Ecore#//EDouble" defaultValueLiteral="45.0"/>
  </eClassifiers>
  <eClassifiers xsi:type="ecore:EClass" name="ObliquePhoto" eSuperTypes="http://flyaq.org/mml/monitoring/1.0#//TakePhoto"/>
</ecore:EPackage>
"""

OWN_MAPPING = """
from flyaq.extensions import Extension, Sweep, TaskSpec
extension = Extension("oblique", ["oblique.ecore"])

@extension.maps_task("ObliquePhotoGridTask")
def oblique(task):
    return TaskSpec(zone=task.zone, strategy=Sweep(task.gridSize / 2), action="ObliquePhoto",
                    altitude=task.altitude, heading=task.tilt)
"""

NO_MAPPING = """
from flyaq.extensions import Extension
extension = Extension("oblique", ["oblique.ecore"])
"""


def _ext_dir(tmp_path, name, source):
    d = tmp_path / name
    d.mkdir()
    (d / "oblique.ecore").write_text(CHILD_ECORE)
    (d / "extension.py").write_text(source)
    return d


def _oblique_task(ws):
    task = ws.models.create("oblique", "ObliquePhotoGridTask", name="t", gridSize=10.0, altitude=30.0, tilt=60.0)
    task.zone = ws.models.create("mml", "Point", coordinate=ws.models.create(
        "mml", "Coordinate", longitude=13.4, latitude=42.35, altitude=30.0))
    return task


def test_monitoring_is_discovered_through_its_entry_point():
    names = [ext.name for ext in discover()]
    assert "monitoring" in names
    ws = Workspace()
    assert "monitoring" in ws.models.packages
    pgt = ws.models.eclass("monitoring", "PhotoGridTask")
    assert ws.has_task_mapping(pgt)
    # without entry points the monitoring metamodel and its mappings are absent
    bare = Workspace(use_entry_points=False)
    assert "monitoring" not in bare.models.packages
    from importlib.metadata import entry_points
    assert any(ep.name == "monitoring" for ep in entry_points(group=ENTRY_POINT_GROUP))


def test_subclass_uses_its_own_mapping_when_given_one(tmp_path):
    ws = Workspace(extension_dirs=[_ext_dir(tmp_path, "own", OWN_MAPPING)])
    spec = ws.task_spec(_oblique_task(ws))
    assert spec.strategy == Sweep(5.0)
    assert spec.heading == 60.0
    assert spec.action.eClass.name == "ObliquePhoto"


def test_subclass_falls_back_to_the_parents_mapping(tmp_path):
    ws = Workspace(extension_dirs=[_ext_dir(tmp_path, "none", NO_MAPPING)])
    task = _oblique_task(ws)
    assert ws.has_task_mapping(task.eClass)
    spec = ws.task_spec(task)
    assert spec.strategy == Sweep(10.0)            # monitoring's PhotoGridTask mapping
    assert spec.action.eClass.name == "TakePhoto"
    assert spec.altitude == 30.0


def test_action_subclass_uses_the_parents_translation(tmp_path):
    ws = Workspace(extension_dirs=[_ext_dir(tmp_path, "own", OWN_MAPPING)])
    photo = ws.models.create("oblique", "ObliquePhoto")
    commands = ws.translate_action(photo, "instant")
    assert [c.command for c in commands] == [203, 2000]     # monitoring's TakePhoto translation


def test_solar_extension_validates_from_the_command_line():
    r = subprocess.run([sys.executable, "-m", "flyaq", "validate", "--extension", str(SOLAR),
                        str(SOLAR / "mission.xmi")], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert "valid: mission 'solar_plant'" in r.stdout


def test_solar_mission_needs_its_extension():
    with pytest.raises(FlyaqError, match="unknown metamodel"):
        Workspace().load_mission(SOLAR / "mission.xmi")


def test_solar_mapping_and_translation():
    ws = Workspace(extension_dirs=[SOLAR])
    mission = ws.load_mission(SOLAR / "mission.xmi")
    assert validate_mission(ws, mission) == []
    task = next(t for t in mission.graph.tasks if t.eClass.name == "PanelInspectionTask")
    spec = ws.task_spec(task)
    assert isinstance(spec.strategy, Search) and spec.strategy.grid_size == 6.0
    assert spec.strategy.target.eClass.name == "Hotspot" and spec.strategy.target is task.hotspot
    assert spec.altitude == 20.0
    commands = ws.translate_action(spec.action, "instant")
    assert commands[0] == MavCommand("thermal image", 2000, (101, 0, 1, 0, 0, 0, 0))
    assert isinstance(commands[1], Report) and "camera 101" in commands[1].text
    # without an explicit action the mapping still gives a thermal image
    task.action = None
    assert ws.task_spec(task).action.eClass.name == "ThermalImage"


def test_solar_capability_is_checked():
    ws = Workspace(extension_dirs=[SOLAR])
    mission = ws.load_mission(SOLAR / "mission.xmi")
    mission.swarm.models[0].capabilities.clear()
    mission.swarm.models[0].capabilities.append("TakePhoto")
    problems = validate_mission(ws, mission)
    assert any("cannot perform ThermalImage" in p for p in problems), problems


def test_solar_extension_is_small_and_self_contained():
    py = list(SOLAR.glob("*.py"))
    assert [p.name for p in py] == ["extension.py"]
    assert sum(len(p.read_text().splitlines()) for p in py) < 60
    text = (SOLAR / "solar.ecore").read_text()
    assert 'eSuperTypes="http://flyaq.org/mml/1.0#//Task"' in text     # MML referenced by nsURI, not by path


@pytest.mark.parametrize("old, new, words", [
    ('name="altitude"', 'name="altitude&quot; x=&quot;1"', "attribute 'altitude\" x=\"1' in 'PanelInspectionTask'"),
    ('name="ThermalImage"', 'name="Thermal&gt;Image"', "class 'Thermal>Image' in 'solar'"),
    ('nsPrefix="solar"', 'nsPrefix="so lar"', "namespace prefix 'so lar'"),
])
def test_an_extension_metamodel_with_a_name_that_is_not_an_identifier_is_refused(tmp_path, old, new, words):
    # such a name would become an XML tag, attribute or namespace prefix in every model flyaq writes
    ext = tmp_path / "solar"
    ext.mkdir()
    (ext / "extension.py").write_text((SOLAR / "extension.py").read_text())
    ecore = (SOLAR / "solar.ecore").read_text()
    assert old in ecore
    (ext / "solar.ecore").write_text(ecore.replace(old, new, 1))
    r = subprocess.run([sys.executable, "-m", "flyaq", "validate", "--extension", str(ext),
                        str(SOLAR / "mission.xmi")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stdout + r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "not an identifier" in lines[0] and words in lines[0], r.stderr
    assert "Traceback" not in r.stderr
