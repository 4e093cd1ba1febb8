"""The fast script generator (skeletons filled per item, syntax proved per skeleton) writes byte for byte what plain
``Template.render`` of every construct writes, for every bundled example in both flavours and with hostile model
strings, and refuses exactly the scripts that do not compile when a template is broken."""

from __future__ import annotations

import json
import random
from pathlib import Path

import jinja2
import pytest

from flyaq.generate import generate, make_environment
from flyaq.generate import render as R
from flyaq.generate import syntax
from flyaq.generate.naming import comment_label
from flyaq.generate.skeleton import Skeletons
from flyaq.generate.viewmodel import build
from flyaq.transform import transform
from flyaq.workspace import Workspace

from helpers import EXAMPLES

CASES = {
    "public_event": (EXAMPLES / "public_event" / "mission.xmi", ()),
    "search_then_sweep": (EXAMPLES / "search_then_sweep" / "mission.xmi", ()),
    "volume_inspection": (EXAMPLES / "volume_inspection" / "mission.xmi", ()),
    "solar": (EXAMPLES / "extensions" / "solar" / "mission.xmi", (EXAMPLES / "extensions" / "solar",)),
}
HOSTILE = json.loads((Path(__file__).parent / "data" / "hostile" / "names.json").read_text())["strings"]


@pytest.fixture(scope="module")
def qbls(tmp_path_factory):
    out = {}
    for name, (mission, ext) in CASES.items():
        ws = Workspace(extension_dirs=ext)
        folder = tmp_path_factory.mktemp(name)
        transform(ws, mission, folder, scripts=False)
        out[name] = ws.models.load(folder / "mission.qbl.xmi")
    return out


def plain_script(env, script):
    """The script as the generator before skeletons made it: every construct through ``Template.render``."""
    states = []
    for s in script.states:
        parts = []
        for t in s.transitions:
            op_code = R.Code(env.get_template(t.op.template).render(op=t.op).rstrip("\n"))
            act_code = None
            if t.action is not None:
                act_code = R.Code(env.get_template(t.action.template).render(a=t.action).rstrip("\n"))
            parts.append({"t": t, "op_code": op_code, "act_code": act_code})
        states.append(R.Code(env.get_template(s.template).render(s=s, parts=parts).rstrip("\n")))
    return env.get_template("script.py.j2").render(script=script, drone=script.drone, states=states,
                                                    views=script.states)


@pytest.mark.parametrize("flavor", ["pymavlink", "dronekit"])
def test_bundled_examples_byte_identical_to_plain_render(qbls, tmp_path, flavor):
    env = make_environment(flavor)
    for name, qbl in qbls.items():
        paths = generate(qbl, tmp_path / name, flavor=flavor)
        scripts = build(qbl).scripts
        assert len(scripts) == len(paths) - 2
        for script in scripts:
            written = (tmp_path / name / "scripts" / script.file_name).read_text(encoding="utf-8")
            assert written == plain_script(env, script), (name, script.file_name)


def _hostile_view(qbl, rng):
    view = build(qbl)
    for script in view.scripts:
        for s in script.states:
            s.name, s.task = rng.choice(HOSTILE), rng.choice(HOSTILE)
            s.label, s.task_label = comment_label(s.name), comment_label(s.task)
            for t in s.transitions:
                t.target_label = comment_label(rng.choice(HOSTILE))
                if t.action is not None:
                    t.action.name = rng.choice(HOSTILE)
    return view


@pytest.mark.parametrize("flavor", ["pymavlink", "dronekit"])
def test_hostile_strings_byte_identical_and_take_the_proof(qbls, flavor, monkeypatch):
    """Model strings of every hostile kind fill the same skeletons; the scripts are proved, not compiled whole."""
    env = make_environment(flavor)
    compiled = []
    real = compile

    def spy(source, *args, **kwargs):
        compiled.append(source)
        return real(source, *args, **kwargs)

    view = _hostile_view(qbls["public_event"], random.Random(3))
    monkeypatch.setattr(R, "compile", spy, raising=False)
    renderer = R._Renderer(env)
    for script in view.scripts:
        text = renderer.script(script)
        assert text == plain_script(env, script)
        assert text not in compiled  # the check compiled the frame with its states as placeholders
        real(text, script.file_name, "exec")


@pytest.mark.parametrize("flavor", ["pymavlink", "dronekit"])
def test_the_real_templates_are_proved(flavor):
    """The shapes of the real templates take the shortcut (else every script would be compiled whole)."""
    env = make_environment(flavor)
    filters = {k: env.filters[k] for k in ("py", "ident", "label", "block")}
    sk = Skeletons(env)
    from flyaq.generate.viewmodel import OpView

    op = OpView("goto.j2", "goto", latitude=42.0, longitude=13.0, altitude=-0.0, heading=None, fluid=True)
    assert syntax.verify(sk.skeleton("goto.j2", {"op": op}), "fragment", filters) is not None


# broken or tricky variants of state.j2 (pymavlink): the fast generator must raise SyntaxError exactly when the
# plainly rendered script does not compile, and write the same text otherwise
HEAD = "def {{ s.func|ident }}(m):\n    # {{ s.label|label }}\n"
TAIL = "    return {{ parts[0].t.target|py }}  # -> {{ parts[0].t.target_label|label }}\n"
VARIANTS = {
    "as is": HEAD + "    m.enter({{ s.index|py }}, {{ s.name|py }})\n{{ parts[0].op_code|block(4) }}\n" + TAIL,
    "in a string": HEAD + "    x = '{{ s.name|py }}'\n" + TAIL,
    "in an f-string": HEAD + "    x = f'{ {{ s.name|py }} }'\n" + TAIL,
    "target": HEAD + "    {{ s.name|py }} = 1\n" + TAIL,
    "tuple target": HEAD + "    ({{ s.name|py }}, a) = 1, 2\n" + TAIL,
    "parameter": "def {{ s.func|ident }}({{ s.name|py }}):\n    return 1\n",
    "attribute": HEAD + "    x = {{ s.index|py }}.real\n" + TAIL,
    "called": HEAD + "    x = {{ s.name|py }}(1)\n" + TAIL,
    "adjacent string": HEAD + "    x = 'a' {{ s.name|py }}\n" + TAIL,
    "power": HEAD + "    x = 2 ** {{ s.index|py }}\n" + TAIL,
    "label in code": HEAD + "    x = {{ s.label|label }}\n" + TAIL,
    "label in string": HEAD + "    x = '{{ s.label|label }}'\n" + TAIL,
    "ident as value": HEAD + "    x = {{ s.func|ident }}\n" + TAIL,
    "block mid-line": HEAD + "    if m: {{ parts[0].op_code|block(0) }}\n" + TAIL,
    "block indented wrong": HEAD + "{{ parts[0].op_code|block(6) }}\n" + TAIL,
    "block at module level": "{{ parts[0].op_code|block(0) }}\n" + HEAD + TAIL,
    "continuation": HEAD + "    x = 1 + \\\n{{ parts[0].op_code|block(4) }}\n" + TAIL,
    "global": HEAD + "    global m\n" + TAIL,
    "missing colon": "def {{ s.func|ident }}(m)\n    return 1\n",
    "open bracket": HEAD + "    m.enter({{ s.index|py }},\n" + TAIL,
    "match": HEAD + "    match m:\n        case {{ s.index|py }}:\n            pass\n" + TAIL,
    "dict keys": HEAD + "    x = { {{ s.index|py }}: 1, {{ s.name|py }}: 2}\n" + TAIL,
    "lambda": HEAD + "    f = lambda {{ s.name|py }}: 1\n" + TAIL,
    "keyword": HEAD + "    m.enter({{ s.name|py }}=1)\n" + TAIL,
    "del": HEAD + "    del a, {{ s.name|py }}\n" + TAIL,
    "decorator": "@{{ s.name|py }}\n" + HEAD + TAIL,
    "if test": HEAD + "    if {{ s.name|py }}:\n        pass\n" + TAIL,
}


def _variant_env(source):
    env = make_environment("pymavlink")
    env.loader = jinja2.ChoiceLoader([jinja2.DictLoader({"state.j2": source}), env.loader])
    return env


def _agrees_with_compile(env, script, case):
    """The fast generator writes the plain script when it compiles, and raises SyntaxError when it does not."""
    plain = plain_script(env, script)
    try:
        compile(plain, "x.py", "exec")
        ok = True
    except SyntaxError:
        ok = False
    if ok:
        assert R._Renderer(env).script(script) == plain, case
    else:
        with pytest.raises(SyntaxError):
            R._Renderer(env).script(script)


@pytest.mark.filterwarnings("ignore::SyntaxWarning")
@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_a_broken_template_gives_a_syntax_error_exactly_when_compile_does(qbls, variant):
    env = _variant_env(VARIANTS[variant])
    rng = random.Random(variant)
    views = [build(qbls["search_then_sweep"]), _hostile_view(qbls["public_event"], rng)]
    for view in views:
        for script in view.scripts:
            for s in script.states:  # numbers of every sign and strings of every kind in the holes
                s.name = rng.choice([*HOSTILE, -1.5, -0.0, [], (), {}, [1, [2, (3,)]], {"a": -1}, True, None, 7])
            _agrees_with_compile(env, script, variant)


def _tree(folder):
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_two_processes_write_what_one_writes(qbls, tmp_path, monkeypatch):
    """Half of the behaviours built and rendered by a forked child: the same files; a child that fails leaves the
    parent to do it all, with the same result."""
    from flyaq import background

    qbl = qbls["public_event"]
    monkeypatch.setattr(R, "PARALLEL_TRANSITIONS", 10**9)
    generate(qbl, tmp_path / "one")
    started = []
    real_call = background.call_in_background
    monkeypatch.setattr(background, "call_in_background", lambda fn: started.append(1) or real_call(fn))
    monkeypatch.setattr(background, "can_fork", lambda: True)
    monkeypatch.setattr(R, "PARALLEL_TRANSITIONS", 0)
    generate(qbl, tmp_path / "two")
    assert started and _tree(tmp_path / "two") == _tree(tmp_path / "one")

    def failing_child():
        raise RuntimeError("child died")

    monkeypatch.setattr(background, "call_in_background", lambda fn: real_call(failing_child))
    generate(qbl, tmp_path / "fallback")
    assert _tree(tmp_path / "fallback") == _tree(tmp_path / "one")


# the script template: where the states stand decides whether they may be placeholders in the check
FRAME_TAIL = "STATES = {\n{% for s in views %}    {{ s.index|py }}: {{ s.func|ident }},\n{% endfor %}}\n"
FRAMES = {
    "as is": "import sys\n{% for code in states %}\n\n{{ code }}\n{% endfor %}\n" + FRAME_TAIL,
    "in a class": "class C:\n{% for code in states %}\n{{ code }}\n{% endfor %}\n" + FRAME_TAIL,
    "in a string": "X = '''\n{% for code in states %}\n{{ code }}\n{% endfor %}'''\n" + FRAME_TAIL,
    "same line": "x = 1; {% for code in states %}{{ code }}\n{% endfor %}\n" + FRAME_TAIL,
    "joined": "{% for code in states %}{{ code }}{% endfor %}\n" + FRAME_TAIL,
    "after a colon": "if True:\n{% for code in states %}{{ code }}\n{% endfor %}\n" + FRAME_TAIL,
    "in brackets": "X = (\n{% for code in states %}{{ code }}\n{% endfor %})\n" + FRAME_TAIL,
    "continued": "x = 1 + \\\n{% for code in states %}{{ code }}\n{% endfor %}\n" + FRAME_TAIL,
    # the STATES table is compiled without its items (render._collapse_tables) only where that decides alike
    "table in an f-string": "{% for code in states %}\n\n{{ code }}\n{% endfor %}\nX = f'''\n" + FRAME_TAIL + "'''\n",
    "table in a string": "{% for code in states %}\n\n{{ code }}\n{% endfor %}\nX = '''\n" + FRAME_TAIL + "'''\n",
    "table deleted": "{% for code in states %}\n\n{{ code }}\n{% endfor %}\ndel (\n" + FRAME_TAIL + ")\n",
    "table as a keyword": "{% for code in states %}\n\n{{ code }}\n{% endfor %}\nf(\n" + FRAME_TAIL + ")\n",
    "table of keywords": "{% for code in states %}\n\n{{ code }}\n{% endfor %}\n"
                         + FRAME_TAIL.replace("{% endfor %}}", "{% endfor %}    9999: if,\n}"),
    "table unclosed": "{% for code in states %}\n\n{{ code }}\n{% endfor %}\n" + FRAME_TAIL[:-2] + "\n",
    "table in a lambda": "{% for code in states %}\n\n{{ code }}\n{% endfor %}\nX = (lambda\n" + FRAME_TAIL
                         + ": 0)\n",
}


@pytest.mark.parametrize("frame", sorted(FRAMES))
def test_a_script_template_gives_a_syntax_error_exactly_when_compile_does(qbls, frame):
    env = make_environment("pymavlink")
    env.loader = jinja2.ChoiceLoader([jinja2.DictLoader({"script.py.j2": FRAMES[frame]}), env.loader])
    for script in build(qbls["public_event"]).scripts:
        _agrees_with_compile(env, script, frame)
