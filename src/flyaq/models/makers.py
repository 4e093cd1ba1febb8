"""Element makers: ``eclass(**features)`` for a new element, fast.

:func:`create_fresh` runs a maker specialised for the class and the feature names in call order (generated once,
see below), which does what :func:`create_generic` does in one loop; both build on :mod:`flyaq.models.elements`.
With the fast paths off (``FLYAQ_FAST=0``, :mod:`flyaq.models.switch`) :func:`create_fresh` is
:func:`create_plain`: pyecore's constructor and setters alone, the same elements.
"""

from __future__ import annotations

from weakref import ref

from pyecore.innerutils import InternalSet
from pyecore.valuecontainer import EValue

from .switch import FAST
from .elements import (_ALL_INSTANCES, _STATE_TEMPLATE, FeaturePlan, FreshValue, _is_abstract, class_table,
                       extend_fresh, new_element)

__all__ = ["create_fresh", "create_generic", "create_plain", "maker_for", "maker_source"]


def create_fresh(eclass, features: dict):
    """``eclass(**features)`` for a new element: single-valued features set directly (as :func:`set_fresh`),
    lists appended (as :func:`extend_fresh`); what this path cannot take goes through pyecore's setters, which also
    raise pyecore's errors (an unknown feature, a value of a wrong type).

    Runs the maker specialised for the class and these feature names in this order (see :func:`maker_for`), which
    does what :func:`create_generic` does, in straight-line code. With the fast paths off: :func:`create_plain`."""
    if not FAST:
        return create_plain(eclass, features)
    keys = tuple(features)
    makers = _MAKERS.get(id(eclass))  # two levels: a nested (id, names) key costs more to hash and compare
    maker = None if makers is None else makers.get(keys)
    if maker is None:
        maker = maker_for(eclass, keys)
    return maker(features)


def create_plain(eclass, features: dict):
    """``eclass(**features)`` by pyecore's constructor and setters alone (lists extended): the path of
    ``FLYAQ_FAST=0``. An int given for a real-valued attribute is stored as a float, the API's promise on both
    paths (:meth:`FeaturePlan.coerce`)."""
    obj = eclass()
    table = class_table(eclass)
    for key, value in features.items():
        plan = table.get(key)
        if plan is None:
            setattr(obj, key, value)  # pyecore's error for an unknown feature
        elif plan.many and isinstance(value, (list, tuple)):
            getattr(obj, key).extend([plan.coerce(v) for v in value])
        elif plan.many:
            setattr(obj, key, value)
        else:
            setattr(obj, key, plan.coerce(value))
    return obj


def create_generic(eclass, features: dict):
    """What :func:`create_fresh` does, as one loop over the features: the reference the specialised makers
    reproduce, and the path of a class no maker is made for (abstract, or the maker cache full)."""
    obj = new_element(eclass)
    if not features:
        return obj
    table = class_table(eclass)
    slots = obj.__dict__
    isset = obj._isset
    for key, value in features.items():
        plan = table.get(key)
        if plan is None:
            setattr(obj, key, value)  # pyecore's error for an unknown feature
            continue
        kind = plan.kind
        if not plan.many:
            if key in slots:
                pass  # a feature named like pyecore's own state: pyecore's setter decides
            elif kind == "attribute":
                if value.__class__ is not plan.ptype and plan.real and value.__class__ is int:
                    value = float(value)
                if value.__class__ is plan.ptype:
                    feature = plan.feature
                    slots[key] = FreshValue(obj, feature, False, False, value)
                    isset[feature] = None
                    continue
            elif kind == "enum" and getattr(value, "eEnum", None) is plan.etype:
                feature = plan.feature
                slots[key] = FreshValue(obj, feature, False, False, value)
                isset[feature] = None
                continue
            elif kind == "reference" and value is not None and plan.reference_ok(value):
                feature = plan.feature
                slots[key] = FreshValue(obj, feature, True, plan.containment, value)
                isset[feature] = None
                if plan.containment:
                    value._container = obj
                    value._containment_feature = feature
                value._inverse_rels.add((obj, feature))
                continue
            setattr(obj, key, plan.coerce(value))
        elif isinstance(value, (list, tuple)):
            if not extend_fresh(obj, plan, value):
                getattr(obj, key).extend([plan.coerce(v) for v in value])
        else:
            setattr(obj, key, value)
    return obj


# -- specialised makers ----------------------------------------------------------------------------------------
#
# A transformation creates hundreds of thousands of elements from a few dozen call sites, each passing the same
# feature names in the same order. ``create_generic`` pays, per feature, a plan lookup, a dispatch on the plan's kind
# and several attribute reads of the plan; a maker does those once per (class, names in order) and runs
# straight-line code. It is generated source compiled once: the source holds nothing but fixed text and numbered
# local names; every metamodel value (feature names, features, types) is bound as a constant in the function's
# namespace (``k0``, ``f0``, ``P0`` ...), so no name from a metamodel (an extension's is untrusted) is ever parsed.

_MAKERS: dict = {}  # id(EClass) -> {feature names in call order: maker}; the EClass stays alive in _TABLES
_MAX_MAKERS = 4096  # beyond this many (class, names) pairs, calls take create_generic: the cache stays bounded
_made = [0]  # how many makers _MAKERS holds

_PROLOGUE = """\
def make(features, /):
    h = E.__dict__.get("abstract")
    if h._value if h.__class__ is _EValue else E.abstract:  # _is_abstract, inlined
        return _create_generic(E, features)  # pyecore's error
    obj = _new(E.python_class)
    d = _copy_state()
    d["_isset"] = isset = _InternalSet()
    d["listeners"] = []
    d["_eternal_listener"] = []
    d["_inverse_rels"] = set()
    d["dyn_inst"] = obj
    obj.__dict__ = d
    if _instances._pending_removals:
        _instances._commit_removals()
    _instances.data.add(_ref(obj, _instances._remove))  # WeakSet.add, as in new_element
"""

# a FreshValue made slot by slot: as FreshValue(obj, f, is_ref, is_cont, v) without the __init__ call
_HOLDER = """\
        h = _new(_FreshValue)
        h.owner = obj
        h.feature = f{i}
        h.is_ref = {is_ref}
        h.is_cont = {is_cont}
        h.generic_type = None
        h._value = v
        d[k{i}] = h
        isset[f{i}] = None
"""

_STEP_ATTRIBUTE = """\
    v = v{i}
    if v.__class__ is P{i} and k{i} not in d:
""" + _HOLDER.format(i="{i}", is_ref=False, is_cont=False) + """\
    else:
        setattr(obj, k{i}, C{i}(v))
"""

# a real-valued attribute: an int is stored as a float (FeaturePlan.coerce)
_STEP_REAL = """\
    v = v{i}
    if v.__class__ is not P{i} and v.__class__ is int:
        v = float(v)
    if v.__class__ is P{i} and k{i} not in d:
""" + _HOLDER.format(i="{i}", is_ref=False, is_cont=False) + """\
    else:
        setattr(obj, k{i}, C{i}(v))
"""

_STEP_ENUM = """\
    v = v{i}
    if k{i} not in d and getattr(v, "eEnum", None) is T{i}:
""" + _HOLDER.format(i="{i}", is_ref=False, is_cont=False) + """\
    else:
        setattr(obj, k{i}, C{i}(v))
"""

# FeaturePlan.reference_ok inlined: its memo by the value's Python class first, the plan's method when the class
# is not memoised yet (it memoises it), then the freshness of a value to contain
_STEP_REFERENCE = """\
    v = v{i}
    if k{i} in d or v is None:
        ok = False
    else:
        ok = B{i}.get(v.__class__)
        if ok is None:
            ok = R{i}(v)
{fresh}\
    if ok:
""" + _HOLDER.format(i="{i}", is_ref=True, is_cont="{is_cont}") + """\
{contain}\
        v._inverse_rels.add((obj, f{i}))
    else:
        setattr(obj, k{i}, C{i}(v))
"""
_FRESH_CHECK = """\
        elif ok:
            ok = v._container is None and v._eresource is None and not v.listeners and not v._eternal_listener
"""
_CONTAIN = """\
        v._container = obj
        v._containment_feature = f{i}
"""

_STEP_SLOW = """\
    setattr(obj, k{i}, C{i}(v{i}))
"""

_STEP_UNKNOWN = """\
    setattr(obj, k{i}, v{i})
"""

_STEP_MANY = """\
    v = v{i}
    if isinstance(v, _list_or_tuple):
        if not _extend_fresh(obj, L{i}, v):
            getattr(obj, k{i}).extend([C{i}(x) for x in v])
    else:
        setattr(obj, k{i}, v)
"""


def _step(i: int, plan: FeaturePlan | None, namespace: dict) -> str:
    """The source of feature ``i``'s assignment (what create_generic's loop body does for its plan) and, into
    ``namespace``, the constants it reads."""
    if plan is None:
        return _STEP_UNKNOWN.format(i=i)  # pyecore's error for an unknown feature
    namespace[f"f{i}"] = plan.feature
    namespace[f"C{i}"] = plan.coerce
    if plan.many:
        namespace[f"L{i}"] = plan
        return _STEP_MANY.format(i=i)
    if plan.kind == "attribute":
        namespace[f"P{i}"] = plan.ptype
        return (_STEP_REAL if plan.real else _STEP_ATTRIBUTE).format(i=i)
    if plan.kind == "enum":
        namespace[f"T{i}"] = plan.etype
        return _STEP_ENUM.format(i=i)
    if plan.kind == "reference":
        namespace[f"B{i}"] = plan.by_type
        namespace[f"R{i}"] = plan.reference_ok
        return _STEP_REFERENCE.format(i=i, is_cont=plan.containment,
                                      fresh=_FRESH_CHECK if plan.containment else "",
                                      contain=_CONTAIN.format(i=i) if plan.containment else "")
    return _STEP_SLOW.format(i=i)


def maker_source(eclass, keys: tuple) -> tuple[str, dict]:
    """The source of the maker of ``eclass`` for the feature names ``keys`` (in this order) and the namespace
    it runs in. Names from the metamodel are only in the namespace (``k0`` ...), never in the source."""
    table = class_table(eclass)
    namespace = {"E": eclass, "_EValue": EValue, "_create_generic": create_generic, "_new": object.__new__,
                 "_copy_state": _STATE_TEMPLATE.copy, "_InternalSet": InternalSet, "_instances": _ALL_INSTANCES,
                 "_ref": ref, "_FreshValue": FreshValue, "_extend_fresh": extend_fresh, "_list_or_tuple": (list, tuple)}
    parts = [_PROLOGUE]
    if keys:
        # the values, by position: the maker is only called with a dict of exactly these keys in this order
        parts.append("    " + "".join(f"v{i}, " for i in range(len(keys))) + "= features.values()\n")
    for i, key in enumerate(keys):
        namespace[f"k{i}"] = key
        parts.append(_step(i, table.get(key), namespace))
    parts.append("    return obj\n")
    return "".join(parts), namespace


def maker_for(eclass, keys: tuple):
    """The maker of ``eclass`` for the feature names ``keys``: ``maker(features)`` is
    ``create_generic(eclass, features)`` for a dict with exactly these keys in this order. Made once and cached;
    an abstract class (pyecore refuses it) or a full cache gets create_generic itself."""
    if _is_abstract(eclass) or _made[0] >= _MAX_MAKERS:
        return lambda features: create_generic(eclass, features)
    source, namespace = maker_source(eclass, keys)  # builds the class table first: it keeps the EClass alive
    exec(compile(source, "<flyaq.models maker>", "exec"), namespace)  # noqa: S102 - fixed text, see above
    maker = _MAKERS.setdefault(id(eclass), {})[keys] = namespace["make"]
    _made[0] += 1
    return maker
