"""The syntax check of generated scripts (render._check_script) accepts exactly what compile() accepts, and the
memoised, direct rendering prints what plain ``Template.render`` prints."""

from __future__ import annotations

import random
import warnings

import pytest

from flyaq.generate import render as R
from flyaq.generate import make_environment
from flyaq.generate.viewmodel import build
from helpers.qbl import build_mission

ACTION = ("# action TakePhoto (instant)\n"
          "m.action('TakePhoto', 'instant', [('mav', 203, (0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0))])")
FRAGMENTS = [ACTION, "m.noop()", "m.land()", "if m: m.x()", "x = 1", "# only comment", "return 3", "m.a(\n1)",
             "for i in m: m.x()\nelse: m.y()", "yield 1", "m.a(); m.b()", "break", "(lambda q: q)(m)",
             "m.a('''x''')", "m.a('\"\"\"')", "m.a(1,\n", "m.a(1))", "else: m.b()"]
SKELETON = ["def state_{i}(m):", "def state_{i}(", "    if m.guard(1):", "    m.enter({i},", "    )", "    '''", "'''",
            "    return {i}", "    else:", "else:", "class C:", "    def g(self):", "@dec", "x = (", ")", "    f(",
            "    lambda", "    try:", "    except E:", "        pass", "    pass", "    for a in b:", "", "    x = 1 +",
            "    global m", "    elif m:", "  m.x()", "    async def h():", "        await m", "    m.y() \\"]


def _block(code, n):
    return "\n".join((" " * n + line) if line.strip() else "" for line in code.split("\n"))


def _accepts(check, text, patterns):
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            if check:
                R._check_script(text, "x.py", patterns)
            else:
                compile(text, "x.py", "exec")
    except (SyntaxError, ValueError):
        return False
    return True


@pytest.fixture(scope="module")
def patterns():
    pats = {f: R._fragment_pattern(f) for f in FRAGMENTS}
    assert pats[ACTION] is not None and pats["# only comment"] is None and pats["break"] is None
    assert pats["m.a(1,\n"] is None and pats["else: m.b()"] is None
    return [p for p in pats.values() if p is not None]


CASES = {
    "statement": ("def state_0(m):\n    m.enter(0)\n" + _block(ACTION, 4) + "\n    if m.guard(1):\n"
                  + _block(ACTION, 8) + "\n    return 1\n"),
    "open bracket before": "def state_0(m):\n    m.enter(0,\n" + _block(ACTION, 4) + "\n    )\n",
    "in a string": "def state_0(m):\n    x = '''\n" + _block(ACTION, 4) + "\n'''\n",
    "parameter list": "def state_0(\n" + _block(ACTION, 4) + "\n):\n    return 1\n",
    "module level": _block(ACTION, 0) + "\nx = (\n" + _block(ACTION, 4) + "\n",
    "unexpected indent": "def state_0(m):\n    m.enter(0)\n" + _block(ACTION, 6) + "\n",
    "dedent": "def state_0(m):\n    if m:\n        m.enter(0)\n" + _block(ACTION, 6) + "\n",
    "global after": "def state_0(m):\n" + _block(ACTION, 4) + "\n    global m\n",
    "keyword argument": "def state_0(m):\n    f(\n" + _block(ACTION, 4) + "\n    )\n",
    "continuation": "def state_0(m):\n    m.enter(0) + \\\n" + _block(ACTION, 4) + "\n",
    "else after": "def state_0(m):\n    if m:\n" + _block("if m: m.x()", 8) + "\n    else:\n        m.y()\n",
    "else attached": "def state_0(m):\n" + _block("if m: m.x()", 4) + "\n    else: m.y()\n",
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_check_agrees_with_compile(name, patterns):
    text = CASES[name]
    assert _accepts(True, text, patterns) == _accepts(False, text, patterns)


def test_check_agrees_with_compile_on_random_texts(patterns):
    rng = random.Random(7)
    frags = [f for f in FRAGMENTS if R._fragment_pattern(f) is not None]
    for _ in range(3000):
        lines = ["def state_0(m):", "    m.enter(0)"] if rng.random() < 0.7 else []
        for i in range(rng.randint(1, 8)):
            if rng.random() < 0.5:
                lines.append(rng.choice(SKELETON).format(i=i))
            else:
                lines.append(_block(rng.choice(frags), rng.choice([0, 2, 4, 8, 12])))
        text = "\n".join(lines) + "\n"
        assert _accepts(True, text, patterns) == _accepts(False, text, patterns), text


def test_generated_scripts_take_the_shortcut(monkeypatch):
    """The repeated actions of a generated script stand as placeholders: the script text itself is not compiled."""
    env = make_environment("pymavlink")
    scripts = build(build_mission()).scripts
    compiled = []
    real = compile

    def spy(source, *args, **kwargs):
        compiled.append(source)
        return real(source, *args, **kwargs)

    monkeypatch.setattr(R, "compile", spy, raising=False)
    texts = [R.render_script(env, s) for s in scripts]
    with_actions = [t for t in texts if t.count("m.action(") >= 2]
    assert with_actions
    for t in with_actions:
        assert t not in compiled
        real(t, "x.py", "exec")


@pytest.mark.parametrize("flavor", ["pymavlink", "dronekit"])
def test_direct_rendering_prints_what_template_render_prints(flavor):
    env = make_environment(flavor)
    renderer = R._Renderer(env)
    for script in build(build_mission()).scripts:
        for s in script.states:
            for t in s.transitions:
                plain = env.get_template(t.op.template).render(op=t.op, t=t, s=s).rstrip("\n")
                assert renderer.item(t.op.template, "op", t.op) == plain
                if t.action is not None:
                    plain = env.get_template(t.action.template).render(a=t.action, t=t, s=s).rstrip("\n")
                    assert renderer.item(t.action.template, "a", t.action) == plain
