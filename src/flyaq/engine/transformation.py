"""Rules, their scheduling, and the context rules see."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

from ..ecoreutil import class_lineage
from ..models.makers import create_fresh
from .trace import Link, Trace

__all__ = ["Transformation", "Rule", "Context", "TransformationError"]


class TransformationError(Exception):
    """A rule failed; the message names the rule and the source element."""


def _specificity(eclass, class_name: str):
    """Distance from ``eclass`` up to the class named ``class_name`` (0 = same class), None if not a subclass."""
    for depth, cls in enumerate(class_lineage(eclass)):
        if cls.name == class_name:
            return depth
    return None


@dataclass
class Rule:
    """A rule: ``kind`` is 'matched', 'lazy', 'unique_lazy' or 'called'.

    ``source`` names the source class (matched and lazy rules); ``to`` maps target pattern names to the target
    class, given as ``"Class"`` or ``("package", "Class")``; ``body(ctx, *sources_or_args, **targets)`` holds the
    bindings and the ``do`` block.
    """

    name: str
    kind: str
    body: Callable
    source: str | None = None
    guard: Callable | None = None
    to: dict = field(default_factory=dict)


class Transformation:
    """A set of rules and helpers, run over one source model into target elements."""

    def __init__(self, name: str, target_package: str):
        self.name = name
        self.target_package = target_package
        self.rules: dict[str, Rule] = {}
        self.helpers: dict[str, Callable] = {}

    # -- declaring rules ------------------------------------------------------------------------------------
    def _declare(self, kind, source=None, guard=None, to=None, name=None):
        def register(fn):
            rule = Rule(name or fn.__name__, kind, fn, source, guard, dict(to or {}))
            if rule.name in self.rules:
                raise ValueError(f"rule {rule.name} declared twice")
            self.rules[rule.name] = rule
            return fn

        return register

    def matched_rule(self, source: str, *, to=None, guard=None, name=None):
        return self._declare("matched", source, guard, to, name)

    def lazy_rule(self, source: str | None = None, *, to=None, name=None):
        return self._declare("lazy", source, None, to, name)

    def unique_lazy_rule(self, source: str | None = None, *, to=None, name=None):
        return self._declare("unique_lazy", source, None, to, name)

    def called_rule(self, *, to=None, name=None):
        return self._declare("called", None, None, to, name)

    def helper(self, fn=None, *, cached=False, name=None):
        """Register a query; ``cached=True`` memoises it on its (hashable or identity-keyed) arguments."""

        def register(f):
            self.helpers[name or f.__name__] = (f, cached)
            return f

        return register(fn) if fn is not None else register

    # -- running --------------------------------------------------------------------------------------------
    def run(self, models, source_roots, **inputs) -> "Context":
        """Run over ``source_roots`` (a list of EObjects); ``inputs`` become ``ctx.inputs``."""
        ctx = Context(self, models, inputs)
        matches = []
        # match phase: every element, in containment order, gets the most specific applicable matched rule
        for root in source_roots:
            for element in [root, *root.eAllContents()]:
                rule = self._select(ctx, element)
                if rule is not None:
                    matches.append((rule, ctx._instantiate(rule, (element,))))
        # apply phase: bindings and do blocks, in match order
        for rule, link in matches:
            ctx._apply(rule, link)
        return ctx

    def _select(self, ctx, element):
        best, best_depth = None, None
        for rule in self.rules.values():
            if rule.kind != "matched":
                continue
            depth = _specificity(element.eClass, rule.source)
            if depth is None:
                continue
            if rule.guard is not None and not rule.guard(ctx, element):
                continue
            if best is None or depth < best_depth:
                best, best_depth = rule, depth
        return best


class Context:
    """What a rule body sees: the models, the inputs, resolution, rule calls and helpers."""

    def __init__(self, transformation: Transformation, models, inputs):
        self.transformation = transformation
        self.models = models
        self.inputs = inputs
        self.trace = Trace()
        self._unique: dict[tuple, Link] = {}
        self._helper_cache: dict = {}
        self.created: list = []
        self._eclasses: dict = {}  # class spec -> EClass: a rule creates thousands of elements of a few classes

    # -- element creation ------------------------------------------------------------------------------------
    def create(self, class_spec, **features):
        """A new target element with ``features`` set (as ``ModelSet.create``: direct while it is fresh)."""
        eclass = self._eclasses.get(class_spec)
        if eclass is None:
            package, cls = class_spec if isinstance(class_spec, tuple) else (self.transformation.target_package,
                                                                              class_spec)
            eclass = self._eclasses[class_spec] = self.models.eclass(package, cls)
        obj = create_fresh(eclass, features)
        self.created.append(obj)
        return obj

    def _instantiate(self, rule: Rule, sources: tuple) -> Link:
        link = Link(rule.name, sources, {pat: self.create(spec) for pat, spec in rule.to.items()})
        self.trace.add(link)
        return link

    def _apply(self, rule: Rule, link: Link, *args):
        try:
            return rule.body(self, *link.sources, *args, **link.targets)
        except TransformationError:
            raise
        except Exception as exc:
            src = ", ".join(_label(s) for s in link.sources)
            raise TransformationError(f"rule {rule.name} on {src}: {exc}") from exc

    # -- resolution (ATL's implicit resolution and resolveTemp) ------------------------------------------------
    def resolve(self, source):
        """The first target the (matched or unique lazy) rule made for ``source``; ``source`` itself if none."""
        links = self.trace.links_for(source)
        return links[0].first() if links else source

    def resolve_temp(self, source, pattern: str):
        for link in self.trace.links_for(source):
            if pattern in link.targets:
                return link.targets[pattern]
        raise TransformationError(f"resolveTemp: no target pattern '{pattern}' for {_label(source)}")

    # -- calling rules ---------------------------------------------------------------------------------------
    def call(self, rule_name: str, *args):
        """Invoke a lazy, unique lazy or called rule; returns its first target (or the body's value if none)."""
        rule = self.transformation.rules.get(rule_name)
        if rule is None:
            raise TransformationError(f"no rule named {rule_name}")
        if rule.kind == "matched":
            raise TransformationError(f"{rule_name} is a matched rule and cannot be called")
        if rule.kind == "unique_lazy":
            key = (rule_name, *[id(a) if not _hashable(a) else a for a in args])
            if key in self._unique:
                link = self._unique[key]
                return link.first() if link.targets else link.result
            link = self._instantiate(rule, tuple(args))
            self._unique[key] = link
            link.result = self._apply(rule, link)
            return link.first() if link.targets else link.result
        if rule.kind == "lazy":
            link = self._instantiate(rule, tuple(args))
            result = self._apply(rule, link)
            return link.first() if link.targets else result
        # called rule: arguments are parameters, not sources to trace by
        if not rule.to:
            try:
                return rule.body(self, *args)
            except TransformationError:
                raise
            except Exception as exc:
                raise TransformationError(f"rule {rule.name}: {exc}") from exc
        link = Link(rule.name, tuple(a for a in args if hasattr(a, "eClass")),
                    {pat: self.create(spec) for pat, spec in rule.to.items()})
        # as in ATL, a called rule is traced by what it creates (one that creates nothing left above, unlinked)
        self.trace.add(link)
        try:
            result = rule.body(self, *args, **link.targets)
        except TransformationError:
            raise
        except Exception as exc:
            raise TransformationError(f"rule {rule.name}: {exc}") from exc
        return link.first() if link.targets else result

    # -- helpers ---------------------------------------------------------------------------------------------
    def __getattr__(self, name):
        helpers = self.__dict__.get("transformation").helpers
        if name not in helpers:
            raise AttributeError(name)
        fn, cached = helpers[name]
        if not cached:
            return lambda *a: fn(self, *a)

        def call(*a):
            key = (name, *[x if _hashable(x) else id(x) for x in a])
            if key not in self._helper_cache:
                self._helper_cache[key] = fn(self, *a)
            return self._helper_cache[key]

        return call


_PLAIN = frozenset({str, int, float, bool, type(None)})


def _hashable(x):
    if x.__class__ in _PLAIN:  # the common keys of unique lazy rules, decided without a lookup
        return True
    if hasattr(x, "eClass"):
        return False
    try:
        hash(x)
        return True
    except TypeError:
        return False


def _label(obj):
    if hasattr(obj, "eClass"):
        name = getattr(obj, "name", None) if obj.eClass.findEStructuralFeature("name") else None
        return f"{obj.eClass.name} '{name}'" if name else obj.eClass.name
    return repr(obj)
