"""Template skeletons: a construct template rendered once per shape, then filled per item with its values.

A drone script repeats a few constructs (a state with a GoTo, a state with a GoTo and a photo) thousands of times
with different values. :class:`Skeletons` renders a template once with *probes* in place of its context: a probe
stands for a path into the context (``s.index``, ``parts[0].op_code``); a filter applied to a probe gives a *hole*
(the filter and its arguments, applied later), and printing a hole or probe leaves a marker in the output. What
decides the template's control flow (a test such as ``is none``, a truth value, a loop's length) is evaluated on
the real values and recorded as a *decision*. The output split at the markers is the skeleton: literal template
text and holes. Another item whose decisions come out the same gets the same skeleton, filled with its own values
through the same filters and ``finalize`` as the template's own render, so the text is the same, byte for byte
(``tests/test_generate_fast.py`` compares it with plain ``Template.render``).

A probe refuses everything else (comparison, arithmetic, ``str``, calling it, a filter that takes the context):
the template is then rendered the ordinary way for every item (:class:`Unprobeable`). So an edited template can
be slower, never different.

>>> sk = Skeletons(make_environment("pymavlink"))     # doctest: +SKIP
>>> sk.render("goto.j2", {"op": op})                  # doctest: +SKIP
'm.goto(42.35, 13.4, 30.0, fluid=False, heading=None)'
"""

from __future__ import annotations

from contextvars import ContextVar

import jinja2

__all__ = ["Skeletons", "Skeleton", "Hole", "Unprobeable"]

_MARK = "\x00"


class Unprobeable(Exception):
    """The template did something with a probe that only its real value could answer."""


def _refuse(*_args, **_kwargs):
    raise Unprobeable("a probe cannot do that")


class _Probe:
    """A path into the render context: ``steps`` are ('a', name) (``environment.getattr``) or ('i', key)."""

    __slots__ = ("_flyaq_session", "_flyaq_path")

    def __init__(self, session, path):
        object.__setattr__(self, "_flyaq_session", session)
        object.__setattr__(self, "_flyaq_path", path)

    def __getattr__(self, name):
        if name.startswith("__"):
            raise AttributeError(name)  # Python's own protocol look-ups: a probe has none of them
        return _Probe(self._flyaq_session, self._flyaq_path + (("a", name),))

    def __getitem__(self, key):
        if type(key) in (_Probe, Hole):
            raise Unprobeable("an index that is itself a probe")
        return _Probe(self._flyaq_session, self._flyaq_path + (("i", key),))

    def __iter__(self):
        value = self._flyaq_session.decide(("iter",), self._flyaq_path)
        return iter([_Probe(self._flyaq_session, self._flyaq_path + (("i", k),)) for k in range(value)])

    def __bool__(self):
        return self._flyaq_session.decide(("bool",), self._flyaq_path)

    def __len__(self):
        return self._flyaq_session.decide(("len",), self._flyaq_path)

    __setattr__ = __eq__ = __ne__ = __lt__ = __le__ = __gt__ = __ge__ = __hash__ = _refuse
    __str__ = __repr__ = __format__ = __call__ = __contains__ = __add__ = __radd__ = __mod__ = __rmod__ = _refuse
    __mul__ = __rmul__ = __sub__ = __rsub__ = __truediv__ = __floordiv__ = __neg__ = __index__ = __int__ = _refuse
    __float__ = __reversed__ = _refuse


class Hole:
    """A filter applied to a probe (or to another hole) with constant arguments; ``name`` is the filter's name."""

    __slots__ = ("name", "func", "base", "args", "kwargs")

    def __init__(self, name, func, base, args, kwargs):
        self.name, self.func, self.base, self.args, self.kwargs = name, func, base, args, kwargs

    __eq__ = __hash__ = __bool__ = __iter__ = __len__ = __str__ = __repr__ = __format__ = __getattr__ = _refuse
    __getitem__ = __call__ = __contains__ = __add__ = __radd__ = __mod__ = _refuse


def _probeable(value):
    t = type(value)
    return t is _Probe or t is Hole


class _Session:
    """One probing render: the context it stands for and the decisions taken, in order."""

    def __init__(self, skeletons, ctx):
        self.skeletons = skeletons
        self.ctx = ctx
        self.decisions = []

    def decide(self, kind, path):
        outcome = self.skeletons.evaluate(kind, path, self.ctx)
        self.decisions.append(((kind, path), outcome))
        return outcome


class Skeleton:
    """Literal text and holes: ``literals[0] + out(holes[0]) + literals[1] + ...``; ``holes`` are probes' paths
    (tuples) or :class:`Hole` objects, each printed through the environment's ``finalize``. ``fill`` (made by
    :meth:`Skeletons.compile`) computes the text from a context."""

    __slots__ = ("literals", "holes", "fill")

    def __init__(self, literals, holes):
        self.literals, self.holes = tuple(literals), tuple(holes)
        self.fill = None


class _Branch:
    __slots__ = ("decision", "children", "outcome")

    def __init__(self, decision, outcome):
        self.decision = decision
        self.children = {}
        self.outcome = outcome  # ctx -> the decision's outcome (Skeletons.evaluate, compiled for its path)


class Skeletons:
    """Skeletons of the templates of ``env`` (one decision tree per template) and their fill functions.
    ``code_filters``: filter functions whose results ``finalize`` passes unchanged (its own made-code type)."""

    def __init__(self, env: jinja2.Environment, code_filters=()):
        self.env = env
        self.code_filters = frozenset(code_filters)
        self._getattr, self._getitem = env.getattr, env.getitem
        self._finalize = env.finalize
        self._probe_env = self._make_probe_env(env)
        self._trees = {}
        self._getters = {}
        self._refused = set()

    # -- the probing environment -------------------------------------------------------------------------------
    @staticmethod
    def _make_probe_env(env):
        cache = None
        if env.bytecode_cache is not None:
            try:  # its own cache files: probing compiles with other filters and finalize than env's
                cache = jinja2.FileSystemBytecodeCache(pattern="__flyaq_probe_%s.cache")
            except (OSError, RuntimeError):
                cache = None
        probe = jinja2.Environment(
            loader=env.loader, undefined=env.undefined, autoescape=env.autoescape,
            keep_trailing_newline=env.keep_trailing_newline, trim_blocks=env.trim_blocks,
            lstrip_blocks=env.lstrip_blocks, bytecode_cache=cache, finalize=_probe_finalize(env.finalize))
        probe.filters = {name: _probe_filter(name, f) for name, f in env.filters.items()}
        probe.tests = {name: _probe_test(name, f) for name, f in env.tests.items()}
        probe.globals = dict(env.globals)
        return probe

    # -- values -----------------------------------------------------------------------------------------------
    def resolve(self, path, ctx):
        value = ctx[path[0]]
        getattr_, getitem = self._getattr, self._getitem
        for kind, key in path[1:]:
            value = getattr_(value, key) if kind == "a" else getitem(value, key)
        return value

    def value(self, hole, ctx):
        if type(hole) is tuple:
            return self.resolve(hole, ctx)
        return hole.func(self.value(hole.base, ctx), *hole.args, **hole.kwargs)

    def evaluate(self, kind, path, ctx):
        value = self.resolve(path, ctx)
        if kind[0] == "iter":
            if type(value) not in (list, tuple):
                raise Unprobeable("a loop over something other than a list")
            return len(value)
        if kind[0] == "bool":
            return bool(value)
        if kind[0] == "len":
            return len(value)
        _, func, args = kind  # a test
        return bool(func(value, *args))

    # -- skeletons ----------------------------------------------------------------------------------------------
    def probe(self, name, ctx, probes=None) -> tuple[list, Skeleton]:
        """Render ``name`` with probes for ``ctx`` (for its keys in ``probes`` only, when given; the others are
        passed as they are): (decisions, skeleton)."""
        session = _Session(self, ctx)
        tmpl = self._probe_env.get_template(name)
        holes = []
        token = _HOLES.set(holes)
        try:
            out = tmpl.render({k: _Probe(session, (k,)) if probes is None or k in probes else v
                               for k, v in ctx.items()})
        except Unprobeable:
            raise
        except Exception as exc:  # anything the probes made fail: the ordinary render decides
            raise Unprobeable(f"{type(exc).__name__}") from exc
        finally:
            _HOLES.reset(token)
        pieces = out.split(_MARK)
        if len(pieces) != 2 * len(holes) + 1 or any(pieces[k] != str(k // 2) for k in range(1, len(pieces), 2)):
            raise Unprobeable("the template's own text holds the marker character")
        return session.decisions, Skeleton(pieces[0::2], holes)

    def skeleton(self, name, ctx) -> Skeleton | None:
        """The skeleton of ``name`` for ``ctx`` (probing when no item of its shape was seen), None when the
        template cannot be probed."""
        if name in self._refused:
            return None
        node = self._trees.get(name)
        try:
            while type(node) is _Branch:
                child = node.children.get(node.outcome(ctx))
                if child is None:
                    break
                node = child
        except Exception:  # this item's values do not answer the shape's questions: the ordinary render will say why
            return None
        if type(node) is Skeleton:
            return node
        try:
            decisions, skel = self.probe(name, ctx)
            self._insert(name, decisions, skel)
        except Unprobeable:
            self._refused.add(name)
            return None
        return skel

    def _insert(self, name, decisions, skel):
        if not decisions:
            if name in self._trees:
                raise Unprobeable("the template decided differently for the same shape")
            self._trees[name] = skel
            return
        node = self._trees.get(name)
        if node is None:
            node = self._trees[name] = self._branch(decisions[0][0])
        for k, (decision, outcome) in enumerate(decisions):
            if type(node) is not _Branch or node.decision != decision:
                raise Unprobeable("the template decided differently for the same shape")
            child = node.children.get(outcome)
            if k == len(decisions) - 1:
                if child is not None:
                    raise Unprobeable("the template decided differently for the same shape")
                node.children[outcome] = skel
            else:
                if child is None:
                    child = node.children[outcome] = self._branch(decisions[k + 1][0])
                node = child

    def getter(self, path):
        """A compiled function ``ctx -> value at path`` (as :meth:`resolve`), made once per path."""
        func = self._getters.get(path)
        if func is None:
            func = self._getters[path] = self.compile(Skeleton(("", ""), (path,)), raw=True)
        return func

    def _branch(self, decision):
        kind, path = decision
        getter = self.getter(path)
        evaluate = self.evaluate

        if kind[0] == "test":
            _, func, args = kind

            def outcome(ctx):
                return bool(func(getter(ctx), *args))
        else:
            def outcome(ctx):
                return evaluate(kind, (0,), {0: getter(ctx)})
        return _Branch(decision, outcome)

    def fill(self, skel: Skeleton, ctx) -> str:
        """The text of ``skel`` with the values of ``ctx``, as the template's own render prints it."""
        if skel.fill is None:
            skel.fill = self.compile(skel)
        return skel.fill(ctx)

    def compile(self, skel: Skeleton, raw: bool = False):
        """A function ``ctx -> text`` for ``skel``: each path prefix read once, each hole's filters applied, each
        output through ``finalize`` (skipped for the filters given as ``code_filters``, whose result ``finalize``
        passes unchanged). Its source holds only indices: names, keys, literals and filters are passed as
        constants, never written into code."""
        consts = []

        def const(value):
            consts.append(value)
            return f"K[{len(consts) - 1}]"

        lines, names = [], {}

        def path_var(path):
            var = names.get(path)
            if var is not None:
                return var
            if len(path) == 1:
                var = names[path] = f"v{len(names)}"
                lines.append(f"    {var} = ctx[{const(path[0])}]")
                return var
            base = path_var(path[:-1])
            var = names[path] = f"v{len(names)}"
            kind, key = path[-1]
            k = const(key)
            if kind == "a":
                if isinstance(key, str) and not hasattr(dict, key):  # what environment.getattr gives a dict
                    lines.append(f"    if type({base}) is dict and {k} in {base}:\n        {var} = {base}[{k}]\n"
                                 f"    else:\n        try:\n            {var} = getattr({base}, {k})\n"
                                 f"        except AttributeError:\n            {var} = GA({base}, {k})")
                else:
                    lines.append(f"    {var} = GA({base}, {k})")
            else:
                lines.append(f"    try:\n        {var} = {base}[{k}]\n    except Exception:\n"
                             f"        {var} = GI({base}, {k})")
            return var

        def hole_expr(hole):
            if type(hole) is tuple:
                return path_var(hole)
            args = "".join(f", {const(a)}" for a in hole.args)
            kwargs = f", **{const(hole.kwargs)}" if hole.kwargs else ""
            return f"{const(hole.func)}({hole_expr(hole.base)}{args}{kwargs})"

        parts = [const(skel.literals[0])]
        for k, hole in enumerate(skel.holes):
            out = f"o{k}"
            expr = hole_expr(hole)
            if raw or (type(hole) is Hole and hole.func in self.code_filters):
                lines.append(f"    {out} = {expr}")
            else:
                lines.append(f"    {out} = str(FIN({expr}))")
            parts += [out, const(skel.literals[k + 1])]
        result = "o0" if raw else f"''.join(({', '.join(parts)},))"  # raw: the first hole's value itself
        source = "def fill(ctx):\n" + "\n".join(lines) + f"\n    return {result}\n"
        scope = {"K": tuple(consts), "GA": self._getattr, "GI": self._getitem, "FIN": self._finalize}
        exec(compile(source, "<flyaq skeleton>", "exec"), scope)
        return scope["fill"]


# the holes of the probing render under way (a context variable: probing is re-entrant per thread)
_HOLES: ContextVar[list] = ContextVar("flyaq_skeleton_holes")


def _probe_finalize(real):
    def finalize(value):
        if _probeable(value):
            holes = _HOLES.get()
            holes.append(value._flyaq_path if type(value) is _Probe else value)
            return f"{_MARK}{len(holes) - 1}{_MARK}"
        return real(value)

    return finalize


def _pass_arg(func) -> bool:
    return getattr(func, "jinja_pass_arg", None) is not None


def _probe_filter(name, func):
    if _pass_arg(func):  # it would see the probing context or environment: only the ordinary render can run it
        return _refuse

    def probe_filter(value, *args, **kwargs):
        if (args or kwargs) and (any(_probeable(a) for a in args) or any(_probeable(v) for v in kwargs.values())):
            raise Unprobeable(f"filter {name} with a probe as argument")
        tp = type(value)
        if tp is _Probe:
            return Hole(name, func, value._flyaq_path, args, kwargs)
        if tp is Hole:
            return Hole(name, func, value, args, kwargs)
        return func(value, *args, **kwargs)  # a real value (a frame's own loop): the filter itself

    return probe_filter


def _probe_test(name, func):
    if _pass_arg(func):
        return _refuse

    def probe_test(value, *args):
        if any(_probeable(a) for a in args) or type(value) is Hole:
            raise Unprobeable(f"test {name} of a filtered value")
        if type(value) is _Probe:
            try:
                hash(args)
            except TypeError:
                raise Unprobeable(f"test {name} with unhashable arguments") from None
            return value._flyaq_session.decide(("test", func, args), value._flyaq_path)
        return func(value, *args)

    return probe_test
