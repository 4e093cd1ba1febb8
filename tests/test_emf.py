"""Eclipse EMF loads every metamodel and model flyaq writes: zero load errors, no unresolved proxy, a clean
Diagnostician (tests/emf/, a small Maven project; Java 17 and Maven are needed, CI installs them)."""

import shutil
import subprocess
from pathlib import Path

import pytest

from flyaq.transform import transform
from flyaq.workspace import Workspace

ROOT = Path(__file__).resolve().parent.parent
PROJECT = ROOT / "tests" / "emf"
SOLAR = ROOT / "examples" / "extensions" / "solar"

pytestmark = [
    pytest.mark.emf,
    pytest.mark.skipif(shutil.which("java") is None or shutil.which("mvn") is None,
                       reason="needs java and mvn (Eclipse EMF check)"),
]


@pytest.fixture(scope="module")
def classpath():
    """Compile the checker and resolve EMF's jars: offline first (the local repository is warm), else online."""
    goals = ["compile", "dependency:build-classpath", "-Dmdep.outputFile=target/classpath.txt"]
    r = None
    for extra in (["-o"], []):
        r = subprocess.run(["mvn", "-q", "-B", *extra, *goals], cwd=PROJECT, capture_output=True, text=True,
                           timeout=900)
        if r.returncode == 0:
            break
    assert r.returncode == 0, f"maven build failed:\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"
    jars = (PROJECT / "target" / "classpath.txt").read_text().strip()
    return f"{PROJECT / 'target' / 'classes'}:{jars}"


def run_check(classpath, *folders):
    return subprocess.run(["java", "-cp", classpath, "org.flyaq.emfcheck.Main", str(ROOT), *map(str, folders)],
                          capture_output=True, text=True, timeout=300)


def test_emf_accepts_every_metamodel_example_and_saved_model(classpath, tmp_path):
    # models as flyaq saves them (load + save of every example) are checked alongside the committed examples
    out = tmp_path / "out"
    examples = [(p, ()) for p in sorted(ROOT.glob("examples/*/mission.xmi"))] + [(SOLAR / "mission.xmi", (SOLAR,))]
    for i, (path, exts) in enumerate(examples):
        ws = Workspace(extension_dirs=exts)
        ws.models.save(ws.load_mission(path), out / f"{i}_{path.parent.name}.xmi")
    r = run_check(classpath, out)
    assert r.returncode == 0, r.stdout + r.stderr
    lines = r.stdout.splitlines()
    for ecore in ("metamodels/mml.ecore", "metamodels/qbl.ecore", "metamodels/extensions/monitoring.ecore",
                  "examples/extensions/solar/solar.ecore"):
        assert any(line.startswith(f"OK {ecore} ") for line in lines), r.stdout
    for path, _ in examples:
        assert any(line.startswith(f"OK {path.relative_to(ROOT)} ") for line in lines), r.stdout
    assert sum(line.startswith("OK ") and str(out) in line for line in lines) == len(examples), r.stdout
    assert not any(line.startswith("FAIL") for line in lines)
    assert lines[-1].startswith("all valid: ")


def trace_lines(stdout):
    return {line.split(" ")[1]: line for line in stdout.splitlines() if line.endswith(" references resolved)")}


def test_emf_resolves_every_reference_of_the_trace_of_every_example(classpath, tmp_path):
    """Each example transformed; its trace.xmi loaded alone in a fresh ResourceSet: EcoreUtil.resolveAll leaves no
    proxy, sources land in the folder's mission.xmi and targets in its mission.qbl.xmi."""
    examples = [(p, ()) for p in sorted(ROOT.glob("examples/*/mission.xmi"))] + [(SOLAR / "mission.xmi", (SOLAR,))]
    folders = []
    for path, exts in examples:
        folders.append(tmp_path / path.parent.name)
        transform(Workspace(extension_dirs=exts), path, folders[-1], scripts=False)
    r = run_check(classpath, *folders)
    assert r.returncode == 0, r.stdout + r.stderr
    traces = trace_lines(r.stdout)
    for folder in folders:
        line = traces[str(folder / "trace.xmi")]
        links = len(Workspace(extension_dirs=(SOLAR,)).load(folder / "trace.xmi").links)
        assert line.startswith("OK ") and f"({links} links, " in line, line
        assert int(line.split(", ")[-1].split()[0]) > links  # every link names a source or a target, most both
    assert not any(line.startswith("FAIL") for line in r.stdout.splitlines()), r.stdout


def test_emf_reports_a_trace_reference_that_does_not_resolve_or_names_the_wrong_file(classpath, tmp_path,
                                                                                    example_plans):
    good = tmp_path / "plan"
    shutil.copytree(example_plans("public_event"), good)  # the session's one transform of the public event
    text = (good / "trace.xmi").read_text()
    cases = {"dangling": ('href="mission.xmi#//@swarm/@drones.0"', 'href="mission.xmi#//@swarm/@drones.9"'),
             "wrong_file": ('<sources href="mission.xmi#//@swarm/@drones.0" xsi:type="mml:Drone"/>',
                            '<sources href="mission.qbl.xmi#//@drones.0" xsi:type="qbl:Drone"/>')}
    for name, (old, new) in cases.items():
        shutil.copytree(good, tmp_path / name)
        assert old in text
        (tmp_path / name / "trace.xmi").write_text(text.replace(old, new, 1))
    r = run_check(classpath, *(tmp_path / name for name in cases))
    assert r.returncode == 1, r.stdout + r.stderr
    fails = [line for line in r.stdout.splitlines() if line.startswith("FAIL") and "(trace)" in line]
    assert any("dangling" in line and "unresolved reference sources" in line for line in fails), r.stdout
    assert any("wrong_file" in line and "is not an element of mission.xmi" in line for line in fails), r.stdout


def test_emf_reports_broken_models(classpath, tmp_path):
    """The checker can fail: a missing required name and a dangling reference are both reported."""
    base = (ROOT / "examples/public_event/mission.xmi").read_text()
    (tmp_path / "noname.xmi").write_text(base.replace('<drones name="d1"', "<drones", 1))
    (tmp_path / "dangling.xmi").write_text(base.replace('model="//@swarm/@models.0"', 'model="other.xmi#//@x"', 1))
    r = run_check(classpath, tmp_path)
    assert r.returncode == 1, r.stdout + r.stderr
    fails = [line for line in r.stdout.splitlines() if line.startswith("FAIL")]
    assert any("noname.xmi" in line and "name" in line for line in fails), r.stdout
    assert any("dangling.xmi" in line for line in fails), r.stdout
