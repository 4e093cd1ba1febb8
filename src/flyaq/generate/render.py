"""Render the view model through the jinja2 templates of one flavour and write the scripts, runtime and swarm.json.

>>> from flyaq.generate import generate_dir        # doctest: +SKIP
>>> generate_dir('out/mission1', flavor='pymavlink')   # reads out/mission1/mission.qbl.xmi   # doctest: +SKIP
[PosixPath('out/mission1/scripts/d1.py'), ..., PosixPath('out/mission1/swarm.json')]

The model-to-text step of the FLYAQ paper (section 5: one Python script per drone, there made with Acceleo). Templates
are rendered with ``StrictUndefined`` and ``autoescape=False``; a ``finalize`` hook refuses to print anything that is
not code the generator made itself, so a model string can reach the output only through the ``py`` filter, which
prints it as an ASCII Python literal.

Speed without a second path of truth: each construct template is rendered once per shape and filled per item
(:mod:`flyaq.generate.skeleton`), its syntax proved once per shape (:mod:`flyaq.generate.syntax`), and a large
model's behaviours are rendered half in a forked child; the text is byte for byte what ``Template.render`` of
every construct gives (``tests/test_generate_fast.py``).
"""

from __future__ import annotations

import json
import keyword
import math
import os
import re
import stat
from importlib import resources as importlib_resources
from pathlib import Path

import jinja2

from ..errors import FlyaqError
from ..models.gcpause import paused_gc
from ..resources import ModelSet, atomic_write_text
from .naming import comment_label
from .skeleton import Skeletons, Unprobeable
from .syntax import FRAGMENT_LINE, PLACEHOLDER, verify
from .syntax import locals_of as _locals
from .viewmodel import build

__all__ = ["FLAVORS", "SHARED_TEMPLATES", "Code", "py_literal", "template_folders", "make_environment", "render_script",
           "generate", "generate_dir", "runtime_source"]

FLAVORS = ("pymavlink", "dronekit")


class Code(str):
    """Text the generator made (rendered fragments, literals, sanitised labels): the only thing templates print."""


_PLAIN = frozenset((type(None), bool, int, str))


def _check_literal(value, depth=0):
    if depth > 50:
        raise FlyaqError("value nested too deeply for a literal")
    tp = type(value)
    if tp in _PLAIN:  # the common leaves first (exact types; subclasses take the isinstance path below)
        return
    if tp is float:
        if not math.isfinite(value):
            raise FlyaqError(f"non-finite number {value!r} cannot be generated")
        return
    if value is None or isinstance(value, (bool, int, str)):
        return
    if isinstance(value, float):
        if not math.isfinite(value):
            raise FlyaqError(f"non-finite number {value!r} cannot be generated")
        return
    if isinstance(value, (list, tuple)):
        for v in value:
            _check_literal(v, depth + 1)
        return
    if isinstance(value, dict):
        for k, v in value.items():
            if not isinstance(k, (str, int)):
                raise FlyaqError("dictionary keys must be strings")
            _check_literal(v, depth + 1)
        return
    raise FlyaqError(f"{type(value).__name__} cannot be generated as a literal")


_CONSTANTS = {None: Code("None"), True: Code("True"), False: Code("False")}
_isfinite = math.isfinite


def py_literal(value) -> Code:
    """An ASCII-only Python literal for plain data (``ast.literal_eval`` gives ``value`` back)."""
    tp = type(value)
    if tp is float:
        if not _isfinite(value):
            _check_literal(value)  # raises
        return Code(ascii(value))
    if tp is str or tp is int:
        return Code(ascii(value))
    if tp is bool or value is None:  # the most common leaves of a script after numbers: fluid=, heading=
        return _CONSTANTS[value]
    _check_literal(value)
    if isinstance(value, bool):
        return Code(repr(value))
    return Code(ascii(value))


_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
# identifiers and labels already made, by their text: a script names the same states and labels many times, and
# every script of a plan the same state functions (bounded: a plan's names, not the model's size, fill them)
_IDENTS: dict = {}
_LABELS: dict = {}
_MEMO_MAX = 1 << 16


def _ident(value) -> Code:
    if type(value) is str:
        code = _IDENTS.get(value)
        if code is not None:
            return code
    text = str(value)
    if not _IDENT.match(text) or keyword.iskeyword(text) or not text.isascii():
        raise FlyaqError(f"not a generator-made identifier: {ascii(text)[:80]}")
    code = Code(text)
    if type(value) is str and len(_IDENTS) < _MEMO_MAX:
        _IDENTS[value] = code
    return code


def _label(value) -> Code:
    if type(value) is str:
        code = _LABELS.get(value)
        if code is None:
            code = Code(comment_label(value))
            if len(_LABELS) < _MEMO_MAX:
                _LABELS[value] = code
        return code
    return Code(comment_label(value))


def _indent(code, width=4) -> Code:
    pad = " " * width
    text = str(code)
    if text.isprintable() and text.strip():  # one line: every line break splitlines knows is unprintable
        return Code(pad + text)
    return Code("\n".join((pad + line) if line.strip() else "" for line in str(code).splitlines()))


def _finalize(value):
    if isinstance(value, Code):
        return value
    raise FlyaqError(f"template printed {type(value).__name__} {ascii(value)[:60]} without the py filter")


def _bytecode_cache():
    """Compiled templates kept between runs (compiling the ~20 templates is a fifth of a small transform).

    jinja2's default cache folder is private to the user (created 0700, refused if another user owns it) and keyed
    by each template's source checksum and the Python version, so a changed template is recompiled. None when no
    such folder can be made (a read-only home, say): templates are then compiled in memory each run."""
    try:
        cache = jinja2.FileSystemBytecodeCache()
    except (OSError, RuntimeError):
        return None
    return cache


# the templates both flavours print alike; a flavour's own folder is searched first, so a flavour overrides one of
# them only by holding a file of the same name
SHARED_TEMPLATES = "common"


def template_folders(flavor: str, root=None) -> list[Path]:
    """The folders ``flavor``'s templates are looked up in, in order: its own, then the shared one. ``root``: the
    folder holding them (default: the installed ``flyaq.generators``; another one to try a changed template)."""
    if flavor not in FLAVORS:
        raise FlyaqError(f"unknown flavour {flavor!r} (one of {', '.join(FLAVORS)})")
    base = importlib_resources.files("flyaq.generators") if root is None else Path(root)
    return [Path(str(base.joinpath(name))) for name in (flavor, SHARED_TEMPLATES)]


def make_environment(flavor: str, root=None) -> jinja2.Environment:
    """The jinja2 environment of one flavour: its templates over the shared ones, printing only :class:`Code`.
    ``root``: as for :func:`template_folders`."""
    folders = template_folders(flavor, root)
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader([str(f) for f in folders]), undefined=jinja2.StrictUndefined,
        autoescape=False, keep_trailing_newline=True, trim_blocks=True, lstrip_blocks=True, finalize=_finalize,
        bytecode_cache=_bytecode_cache())
    env.filters["py"] = py_literal
    env.filters["ident"] = _ident
    env.filters["label"] = _label
    env.filters["block"] = _indent
    return env


# The syntax check of a script (see _check_script). A fragment may stand in it as a one-line placeholder when its
# lines are flat (printable ASCII without a leading blank: no tab, form feed, carriage return or other line break).
_FRAGMENT_LINE = FRAGMENT_LINE
_MARK = PLACEHOLDER
_DECLARATION = re.compile(r"\b(?:global|nonlocal)\b")


# fragments' patterns by their text, kept between generate calls: a fragment's pattern depends on its text alone,
# and each new one costs a compile and a regex (bounded: a plan's few hundred distinct actions and operations)
_PATTERNS: dict = {}


def _fragment_pattern(code):
    """For a fragment that compiles on its own as a function body: the regex of its lines as ``block`` indents them
    (whole lines, any one indent); None when the fragment cannot be checked apart."""
    text = str(code)
    if text in _PATTERNS:
        return _PATTERNS[text]
    pattern = _PATTERNS[text] = _make_fragment_pattern(text)
    if len(_PATTERNS) > _MEMO_MAX:
        _PATTERNS.clear()
    return pattern


def _make_fragment_pattern(code):
    lines = code.split("\n")
    if not all(_FRAGMENT_LINE.match(line) for line in lines):
        return None
    try:
        compile("def _(m):\n" + "\n".join("    " + line for line in lines) + "\n", "<fragment>", "exec")
    except Exception:  # SyntaxError above all: the fragment is then only checked within the script
        return None
    return re.compile("^(?P<pad> *)" + "\n(?P=pad)".join(re.escape(line) for line in lines) + "$", re.M)


def _check_script(text, file_name, patterns):
    """Raise SyntaxError unless ``compile(text)`` succeeds, compiling a cheaper equivalent when it can.

    ``patterns`` (from :func:`_fragment_pattern`) match fragments that compiled on their own as the body of
    ``def _(m):``, so each is one or more complete flat statements (plus comments) whose brackets and strings close
    within it. Every whole-line occurrence of one in ``text`` is replaced by ``<indent>_flyaq_fragment_<k> =
    0``; if that text compiles and every ``_flyaq_fragment_<k>`` is a local variable of a top-level function (so each
    placeholder was a statement of a function body: not inside a string, brackets, a parameter list or a nested
    function), then ``text`` compiles too: at a statement position of a function, one simple statement can be
    replaced by any suite of complete statements at the same indent. The shortcut is taken only when ``text`` has no
    backslash (no line continuation can join a placeholder to a neighbour), no ``global``/``nonlocal`` word and no
    ``_flyaq_fragment_`` of its own; otherwise, or when any step fails, ``text`` itself is compiled, which gives the
    exact error."""
    if not patterns or "\\" in text or _MARK in text or _DECLARATION.search(text):
        compile(text, file_name, "exec")
        return
    count = 0

    def mark(match):
        nonlocal count
        count += 1
        return f"{match.group('pad')}{_MARK}{count} = 0"

    check = text
    for pattern in patterns:
        check = pattern.sub(mark, check)
    try:
        module = compile(check, file_name, "exec")
    except Exception:  # the text itself is compiled below, for its exact error
        module = None
    if module is None or not count or len({f"{_MARK}{i}" for i in range(1, count + 1)} - _locals(module)):
        compile(text, file_name, "exec")


class _Renderer:
    """Renders the construct templates of one environment for one :func:`generate` call.

    Each template is loaded once (``env.get_template`` checks the file's date on every call) and called through its
    compiled render function with a context built as ``Template.render`` builds it, minus the per-call copy of the
    environment's globals ``ChainMap``. An operation or action template sees only its item (``op`` / ``a``), so its
    text is a function of that item alone and is rendered once per distinct item: items are plain-data dataclasses
    whose ``repr`` shows every field exactly (types, ``-0.0``), which makes it the memo key. GoTo operations are the
    exception: each carries its own waypoint, so memoising them would only cost the key."""

    def __init__(self, env):
        self.env = env
        self._templates = {}
        self._memo = {}
        self._patterns = {}
        self._context = env.context_class
        # finalize passes what these filters return (Code) unchanged
        self._skeletons = Skeletons(env, code_filters=(py_literal, _ident, _label, _indent))
        self._filters = {"py": env.filters["py"], "ident": env.filters["ident"], "label": env.filters["label"],
                         "block": env.filters["block"]}
        self._proofs = {}
        self._by_id = {}

    def template(self, name):
        entry = self._templates.get(name)
        if entry is None:
            tmpl = self.env.get_template(name)
            entry = self._templates[name] = (tmpl, dict(tmpl.globals))
        return entry

    def render(self, name, ctx) -> str:
        tmpl, glob = self.template(name)
        parent = glob.copy()
        parent.update(ctx)
        env = self.env
        try:
            return env.concat(tmpl.root_render_func(self._context(env, parent, tmpl.name, tmpl.blocks)))
        except Exception:
            env.handle_exception()

    def fast(self, name, ctx) -> tuple[str, object]:
        """(what :meth:`render` returns, the skeleton it was filled from or None): from the template's skeleton for
        this shape of ``ctx`` when it has one."""
        skeletons = self._skeletons
        skel = skeletons.skeleton(name, ctx)
        if skel is not None:
            try:
                return skeletons.fill(skel, ctx), skel
            except Exception:  # a value the filters refuse: the ordinary render raises the template's own error
                pass
        return self.render(name, ctx), None

    def proof(self, skel, what):
        """The syntax proof of a skeleton (:func:`flyaq.generate.syntax.verify`), made once."""
        if skel is None:
            return None
        entry = self._proofs.get(id(skel))
        if entry is None:
            entry = self._proofs[id(skel)] = (verify(skel, what, self._filters), skel)
        return entry[0]

    def item(self, name, var, item) -> Code:
        """The code of one operation or action: ``name`` rendered with ``var`` = ``item`` and nothing else."""
        seen = self._by_id.get(id(item))  # the view model shares one view per action: its repr is made once
        if seen is not None and seen[0] is item and seen[1] == name:
            return seen[2]
        key = (name, repr(item))
        code = self._memo.get(key)
        if code is None:
            code = self._memo[key] = Code(self.render(name, {var: item}).rstrip("\n"))
        if var == "a":  # actions are not changed once built; operations (GoTo aside) are few per script
            self._by_id[id(item)] = (item, name, code)
        return code

    def _proved_item(self, code) -> bool:
        """Whether a memoised fragment compiles alone as flat statements of a function body (checked once)."""
        if code not in self._patterns:
            self._patterns[code] = _fragment_pattern(code)
        return self._patterns[code] is not None

    def script(self, script) -> str:
        """One drone script: each operation and action through its own template, then states, then the script.

        A template bug must not produce a broken script: the text must compile. What the skeletons prove
        (:mod:`flyaq.generate.syntax`) is not compiled again: a state whose skeleton is proved and whose fragments
        are proved stands in the check of the script as a placeholder, with its neighbours."""
        item, fast, proof, proved_item = self.item, self.fast, self.proof, self._proved_item
        getter = self._skeletons.getter
        state_codes, state_ok = [], []
        uses = {}
        for s in script.states:
            parts = []
            fragments = set()  # this state's fragments that compile alone
            for t in s.transitions:
                op = t.op
                if op.kind == "goto":
                    text, skel = fast(op.template, {"op": op})
                    op_code = Code(text.rstrip("\n"))
                    if proof(skel, "fragment") is not None:
                        fragments.add(op_code)
                else:
                    op_code = item(op.template, "op", op)
                    if proved_item(op_code):
                        fragments.add(op_code)
                act_code = None
                if t.action is not None:
                    act_code = item(t.action.template, "a", t.action)
                    uses[act_code] = uses.get(act_code, 0) + 1
                    if proved_item(act_code):
                        fragments.add(act_code)
                parts.append({"t": t, "op_code": op_code, "act_code": act_code})
            ctx = {"s": s, "parts": parts}
            text, skel = fast(s.template, ctx)
            state_codes.append(Code(text.rstrip("\n")))
            sp = proof(skel, "state")
            ok = sp is not None
            if ok:
                try:
                    ok = all(getter(path)(ctx) in fragments for path in sp.blocks) and \
                        all(getter(path)(ctx) != "__debug__" for path in sp.idents)
                except Exception:  # a path this state does not have: compiled with the script
                    ok = False
            state_ok.append(ok)
        frame = {"script": script, "drone": script.drone, "states": state_codes, "views": script.states}
        text, check = self._frame(frame, state_ok)
        if check is not None:
            if _check_frame(check, script.file_name):
                return text
            compile(text, script.file_name, "exec")  # the exact error, or a script the shortcut could not see
            return text
        # no frame skeleton: repeated actions stand as placeholders in the check of the whole script (at most 8
        # of them, each is a scan of the text)
        patterns = []
        for code, n in sorted(uses.items(), key=lambda kv: -kv[1])[:8]:
            if n < 2:
                break
            if proved_item(code):
                patterns.append(self._patterns[code])
        _check_script(text, script.file_name, patterns)
        return text

    def _frame(self, ctx, state_ok):
        """(script text, check text or None): the script template probed with its states as holes, each printed
        as it is; in the check text each run of proved states (only line breaks between them, from the start of a
        line to its end) is one placeholder statement ``_flyaq_states_<k> = 0``."""
        name = "script.py.j2"
        try:
            _, skel = self._skeletons.probe(name, ctx, probes=("states",))
        except Unprobeable:
            return self.render(name, ctx), None
        codes = ctx["states"]
        holes = skel.holes
        if any(len(h) != 2 or h[0] != "states" or h[1][0] != "i" or type(h[1][1]) is not int for h in holes
               if type(h) is tuple) or any(type(h) is not tuple for h in holes):
            return self.render(name, ctx), None
        lits = skel.literals
        finalize = self.env.finalize
        texts = [str(finalize(codes[h[1][1]])) for h in holes]
        out = [lits[0]]
        for text, lit in zip(texts, lits[1:]):
            out += [text, lit]
        n = len(holes)
        # a proved state from the start of a line to the end of one may stand in a placeholder, with the proved
        # states after it that only line breaks separate from it
        place = [state_ok[h[1][1]] and (lits[k].endswith("\n") or (k == 0 and lits[0] == ""))
                 and (lits[k + 1].startswith("\n") or (k == n - 1 and lits[k + 1] == ""))
                 for k, h in enumerate(holes)]
        check = [lits[0]]
        k = 0
        while k < n:
            if place[k]:
                j = k
                while j + 1 < n and place[j + 1] and lits[j + 1] and set(lits[j + 1]) <= {"\n"}:
                    j += 1
                check += [f"_flyaq_states_{k} = 0", lits[j + 1]]
                k = j + 1
            else:
                check += [texts[k], lits[k + 1]]
                k += 1
        return "".join(out), "".join(check)


# a table of numbered functions as a whole line-initial assignment, one ``<int>: <name>,`` line per item (the
# frame's STATES = {...}: its parse was nine tenths of the check of a 100-drone plan's frames)
_TABLE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]* = \{\n(?:    (?:0|[1-9][0-9]*): [A-Za-z_][A-Za-z0-9_]*,\n)+\}$", re.M)
_TABLE_NAME = re.compile(r": ([A-Za-z_][A-Za-z0-9_]*),\n")


def _collapse_tables(check):
    """``check`` with the items of each :data:`_TABLE` dropped (``NAME = {}``), which compiles only if ``check``
    does (and, outside an f-string, whenever it does): each dropped item is a decimal literal, a colon and a non-keyword name (a load), so the table
    is a dict display; in code, a dict display may stand wherever ``{}`` may (the grammar does not tell them apart,
    and a name load is never a compile error without ``global``/``nonlocal``, which the check refuses). The
    table starts a line and has no quote or backslash: it cannot be inside a comment or a one-line string, and
    inside a longer string its text is only text (except in an f-string, where ``{}`` does not compile)."""
    def collapse(match):
        text = match.group(0)
        if any(keyword.iskeyword(name) for name in _TABLE_NAME.findall(text)):
            return text  # left for the compiler to refuse
        return text[: text.index("{") + 1] + "}"

    return _TABLE.sub(collapse, check)


def _check_frame(check, file_name) -> bool:
    """Whether ``check`` (a script with runs of proved states as placeholders) compiles with every placeholder a
    statement of the module (a name it stores at top level); then the script compiles too: a simple statement at
    the top level can be replaced by complete top-level statements. Tables of numbered functions are compiled
    without their items (:func:`_collapse_tables`)."""
    if "\\" in check or _MARK in check or _DECLARATION.search(check):
        return False
    try:
        module = compile(_collapse_tables(check), file_name, "exec")
    except Exception:  # the script itself is compiled, for its exact error
        return False
    wanted = set(re.findall(r"^(_flyaq_states_\d+) = 0$", check, re.M))
    return bool(wanted) and wanted <= set(module.co_names) and check.count("_flyaq_states_") == len(wanted)


def render_script(env, script) -> str:
    """One drone script: each operation and action through its own template, then states, then the script."""
    return _Renderer(env).script(script)


def runtime_source() -> str:
    return importlib_resources.files("flyaq.generators").joinpath("runtime/flyaq_runtime.py").read_text("utf-8")


def generate(qbl_root, out_dir, *, flavor: str = "pymavlink", swarm: dict | None = None) -> list[Path]:
    """Write ``out_dir/scripts/<drone>.py`` per behaviour, ``out_dir/scripts/flyaq_runtime.py`` and
    ``out_dir/swarm.json``; return the written paths (scripts first)."""
    # the view model of a large plan is a million small objects, all kept until the files are written: a cyclic
    # collection could free none of them and would walk them all, each time (two fifths of the CPU of the first
    # generation of the 100-drone benchmark). The view model holds no reference cycle, so it is freed as _generate
    # returns, before the collector resumes (which then has none of it to walk; the renderer leaves a few hundred).
    with paused_gc():
        return _generate(qbl_root, Path(out_dir), flavor, swarm)


def _generate(qbl_root, out, flavor, swarm) -> list[Path]:
    env = make_environment(flavor)
    scripts_dir = out / "scripts"
    view, texts = _scripts(env, qbl_root, swarm)
    rendered = [(scripts_dir / name, text) for name, text in texts]
    written = []
    for path, text in rendered:
        atomic_write_text(path, text)
        written.append(path)
    rt = scripts_dir / "flyaq_runtime.py"
    atomic_write_text(rt, runtime_source())
    written.append(rt)
    data = view.swarm.to_json()
    data["flavor"] = flavor
    if (out / "mission.xmi").is_file():
        # what each script tells its vehicle at start-up (speeds, rates, battery failsafe), as an integrator
        # configures a real vehicle: from the drone models of the plan's mission
        from ..vehicledata import add_vehicle_data

        add_vehicle_data(data, out)
    sj = out / "swarm.json"
    atomic_write_text(sj, json.dumps(data, indent=2, ensure_ascii=True) + "\n")
    written.append(sj)
    return written


# transitions of a model worth a second process (the 100-drone benchmark has 53,000; a child costs ~10 ms)
PARALLEL_TRANSITIONS = 20_000


def _scripts(env, qbl_root, swarm):
    """(view model, [(file name, script text)]): on a POSIX machine with two cores and a large model, a forked child
    builds and renders the second half of the behaviours while this process does the first (each from the same
    model, so the same texts). If either fails, everything is done again here in order, so the errors are those of
    one process. The view model's swarm describes every drone either way."""
    from ..background import call_in_background, can_fork

    def texts(view):
        renderer = _Renderer(env)
        return [(s.file_name, renderer.script(s)) for s in view.scripts]

    is_model = qbl_root is not None and qbl_root.eClass.name == "BehaviourModel"
    behaviours = list(qbl_root.behaviours) if is_model else []
    size = sum(len(b.transitions) for b in behaviours) if len(behaviours) >= 2 else 0
    if size >= PARALLEL_TRANSITIONS and can_fork():
        half = len(behaviours) // 2
        job = call_in_background(lambda: texts(build(qbl_root, swarm, behaviours=range(half, len(behaviours)))))
        try:
            view = build(qbl_root, swarm, behaviours=range(half))
            first = texts(view)
        except Exception:  # noqa: BLE001 - done again below in order, for the first error of one process
            first = None
        except BaseException:
            job.cancel()
            raise
        rest = job.result(None)
        if first is not None and rest is not None:
            return view, first + rest
    view = build(qbl_root, swarm)
    return view, texts(view)


def generate_dir(directory, flavor: str = "pymavlink", swarm: dict | None = None, *, models=None) -> list[Path]:
    """Read ``directory/mission.qbl.xmi`` and :func:`generate` into ``directory``: the scripts and swarm.json are
    replaced together, with no script of a drone the plan no longer has (a copy of the plan folder, its files hard
    links, gets the new ones and replaces the folder in one step: :mod:`flyaq.folderswap`). The models and the
    manifest stay (scripts are not part of the plan digest). ``models``: the ModelSet to load with (a
    workspace's, for extensions)."""
    from ..folderswap import StagedFolder, link_copy, os_error_line
    from ..simulate.procs import LOCK_NAME as SIMULATE_LOCK  # not while the plan is flown

    directory = Path(directory)
    root = (models or ModelSet()).load(directory / "mission.qbl.xmi")
    staged = StagedFolder(directory, mode=stat.S_IMODE(os.stat(directory).st_mode), lock_name=SIMULATE_LOCK)
    try:
        with staged:
            link_copy(directory, staged.path, skip=("scripts", "swarm.json"))
            written = generate(root, staged.path, flavor=flavor, swarm=swarm)
            staged.commit()
    except OSError as exc:
        raise FlyaqError(os_error_line(exc, directory, staged.path)) from None
    return [directory / p.relative_to(staged.path) for p in written]
