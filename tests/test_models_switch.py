"""The switch of the fast model paths (flyaq.models.switch): FLYAQ_FAST=0 and an untested pyecore run plain pyecore,
with the same bytes; the compatibility shims give the objects of flyaq.models."""

import hashlib
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from flyaq import fresh, resources, xmiread
from flyaq.models import (atomic, digests, elements, gcpause, makers, reader, registry, switch, writersteps,
                          xmlsafe)

ROOT = Path(__file__).resolve().parent.parent
SOLAR = ROOT / "examples" / "extensions" / "solar"


def _env(**extra):
    env = {k: v for k, v in os.environ.items() if k != "FLYAQ_FAST"}
    env.update(extra)
    return env


def _run(args, **env):
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, env=_env(**env), cwd=ROOT,
                          timeout=120)


@pytest.mark.parametrize("value,version,on", [
    (None, "0.15.2", True), ("1", "0.15.2", True), ("", "0.15.2", True),
    ("0", "0.15.2", False), ("false", "0.15.2", False), (" OFF ", "0.15.2", False), ("no", "0.15.2", False),
    (None, "0.16.0", False), (None, "0.15.1", False), (None, None, False), ("1", "0.14.0", False),
])
def test_the_setting_follows_the_variable_and_the_tested_versions(value, version, on):
    fast, reason = switch.decide(value, version)
    assert fast is on
    assert reason.startswith("on" if on else "off")
    if version not in switch.TESTED_PYECORE and not (value or "").strip().lower() in ("0", "false", "off", "no"):
        assert str(version) in reason and "0.15.2" in reason  # says which version and what was tested


def test_the_installed_pyecore_is_a_tested_one():
    # the pin in pyproject.toml and the tested list agree with what this suite runs on
    from importlib.metadata import version

    assert version("pyecore") in switch.TESTED_PYECORE
    pin = next(line for line in (ROOT / "pyproject.toml").read_text().splitlines() if '"pyecore>=' in line)
    assert "<0.16" in pin and ">=0.15.2" in pin


_PROBE = """
from flyaq.models import ModelSet, elements, makers, reader, switch, writer
ms = ModelSet()
c = ms.create("mml", "Coordinate", longitude=1, latitude=2.5)
print(switch.FAST, writer.FAST_XMI, reader.FAST, elements.value_of is elements._value_of_plain,
      type(c.__dict__["longitude"]).__name__, c.longitude.__class__.__name__)
"""


def test_fast_off_builds_reads_and_writes_with_plain_pyecore():
    out = _run(["-c", _PROBE], FLYAQ_FAST="0")
    assert out.returncode == 0, out.stderr
    # no fast writer, no fast reader, value_of is getattr, elements hold pyecore's own EValue; an int given for a
    # real-valued coordinate is still a float (the API's promise)
    assert out.stdout.split() == ["False", "False", "False", "True", "EValue", "float"]
    assert out.stderr == ""  # asked for: nothing to warn about
    on = _run(["-c", _PROBE])
    assert on.stdout.split() == ["True", "True", "True", "False", "FreshValue", "float"]


def test_version_says_whether_the_fast_paths_run():
    assert "fast model paths: on (pyecore 0.15.2)" in _run(["-m", "flyaq", "--version"]).stdout
    assert "fast model paths: off (FLYAQ_FAST=0)" in _run(["-m", "flyaq", "--version"], FLYAQ_FAST="0").stdout


def test_an_untested_pyecore_turns_the_fast_paths_off_and_says_why_once(tmp_path):
    # importlib.metadata finds this distribution first (PYTHONPATH precedes site-packages); the pyecore imported is
    # still the installed one, so the run shows what a user with another version gets
    dist = tmp_path / "pyecore-0.16.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: pyecore\nVersion: 0.16.0\n")
    path = os.pathsep.join(p for p in (str(tmp_path), os.environ.get("PYTHONPATH")) if p)
    version = _run(["-m", "flyaq", "--version"], PYTHONPATH=path)
    assert "fast model paths: off (pyecore 0.16.0 is not a version they were tested with: 0.15.2)" in version.stdout
    out = _run(["-c", "import flyaq.resources, flyaq.fresh, flyaq.xmiread, flyaq.models.writer as w; "
                      "print(w.FAST_XMI)"], PYTHONPATH=path)
    assert out.stdout.split() == ["False"]
    assert out.stderr.count("fast model paths off (pyecore 0.16.0") == 1, out.stderr
    assert len(out.stderr.splitlines()) == 1


def _transform_digests(tmp_path, label, env):
    """SHA-256 of every file ``flyaq transform`` writes for each bundled example, by example and relative path."""
    examples = [(p, []) for p in sorted(ROOT.glob("examples/*/mission.xmi"))]
    examples.append((SOLAR / "mission.xmi", ["--extension", str(SOLAR)]))
    digests = {}
    for mission, extra in examples:
        out = tmp_path / label / mission.parent.name
        run = _run(["-m", "flyaq", "transform", str(mission), "-o", str(out), *extra], **env)
        assert run.returncode == 0, (mission, run.stderr[-500:])
        for f in sorted(out.rglob("*")):
            if f.is_file():
                digests[(mission.parent.name, f.relative_to(out).as_posix())] = hashlib.sha256(
                    f.read_bytes()).hexdigest()
    return digests


def test_every_example_transforms_to_the_same_bytes_with_and_without_the_fast_paths(tmp_path):
    """What CI runs both ways: every file of every bundled example's plan, and the checker's report of one."""
    fast = _transform_digests(tmp_path, "fast", {})
    plain = _transform_digests(tmp_path, "plain", {"FLYAQ_FAST": "0"})
    assert {name for name, _ in fast} == {"public_event", "search_then_sweep", "volume_inspection", "laquila", "solar"}
    assert any(path.startswith("scripts/") for _, path in fast)  # the scripts are compared too
    assert plain == fast
    # and a plan read back (flyaq check loads every model: the fast reader, or pyecore's) gets the same verdict
    plan = tmp_path / "fast" / "public_event"
    checks = [_run(["-m", "flyaq", "check", str(plan)], **env) for env in ({}, {"FLYAQ_FAST": "0"})]
    assert checks[0].returncode == checks[1].returncode == 0, checks[1].stderr[-500:]
    reports = [re.sub(r"\b\d+\.\d+ s\b", "(time) s", c.stdout) for c in checks]  # the report says how long it took
    assert reports[0] == reports[1] and "plan is safe" in reports[0]


def test_the_shims_re_export_the_objects_of_flyaq_models():
    homes = [vars(m) for m in (atomic, digests, elements, gcpause, makers, reader, registry, writersteps, xmlsafe)]
    for shim in (resources, fresh, xmiread):
        assert shim.__all__
        for name in shim.__all__:  # every name is an object of flyaq.models: nothing is defined in a shim
            assert any(home.get(name, home) is getattr(shim, name) for home in homes), (shim.__name__, name)
    assert resources.ModelSet is registry.ModelSet and resources.SAFE_PARSER is xmlsafe.SAFE_PARSER
    assert fresh.create_fresh is makers.create_fresh and fresh.value_of is elements.value_of
    assert fresh.paused_gc is gcpause.paused_gc and xmiread.read is reader.read
