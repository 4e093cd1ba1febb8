"""Fast construction of *fresh* model elements: what pyecore's setters do, without what a fresh element cannot need.

A plan of 100 drones has more than half a million QBL, Cover and trace elements. pyecore's generic setter checks the
value's type through several layers, builds a notification for listeners that a new element cannot have yet, and
fetches the feature's default value for every new slot: about 10 µs per assignment, most of the transformation's
time. An element that was created a moment ago and is in no resource and no container has no listener, no previous
value and no opposite to update, so setting one of its features only has to:

* check the value's type (exact Python type of an attribute, the EClass lineage of a referenced element, the
  enumeration of a literal);
* store the value in the slot pyecore reads (an ``EValue`` / ``ECollection`` under the feature's name in the
  element's ``__dict__``) and mark the feature as set;
* for a containment, make the element the value's container (only when the value has no container yet);
* for any reference, record the inverse relation pyecore keeps for ``eDelete``.

Anything else (a feature with an eOpposite, a value already contained, a derived feature, a wrong type) takes
pyecore's own setter, which also raises pyecore's own error. ``tests/test_fresh.py`` checks that both paths give
elements pyecore cannot tell apart (same slots, same set features, same containers, the same XMI).
"""

from __future__ import annotations

import gc
from contextlib import contextmanager
from weakref import ref

from pyecore.ecore import EClass, EDataType, EEnum, EObject
from pyecore.innerutils import InternalSet
from pyecore.valuecontainer import ECollection, EList, EOrderedSet, EValue, PyEcoreValue

__all__ = ["new_element", "create_fresh", "create_generic", "maker_for", "maker_source", "value_of", "FeaturePlan",
           "FreshValue", "class_table", "plan_for", "set_fresh", "extend_fresh", "is_fresh", "paused_gc"]

_PLAIN_TYPES = (float, int, str, bool)


_ALL_INSTANCES = EObject._instances  # the WeakSet behind EClass.allInstances()

# The instance state ``EObject.__new__`` gives, in its order; the five values that must be new objects per element
# (``_isset``, two listener lists, ``_inverse_rels``, ``dyn_inst``) are replaced in each copy.
_STATE_TEMPLATE = {"_internal_id": None, "_isset": None, "_container": None, "_containment_feature": None,
                   "_eresource": None, "listeners": None, "_eternal_listener": None, "_inverse_rels": None,
                   "_staticEClass": False, "dyn_inst": None}


def _is_abstract(eclass) -> bool:
    """``eclass.abstract``, read from its value holder when it has pyecore's (cheaper than the descriptor)."""
    holder = eclass.__dict__.get("abstract")
    if holder.__class__ is EValue:
        return holder._value
    return eclass.abstract


def new_element(eclass):
    """``eclass()`` for a dynamic class: the instance state ``EObject.__new__`` gives, without the generic
    constructor chain (metaclass call, keyword loop, three ``__init__`` levels): about half the cost of an element.
    (A maker's prologue, ``_PROLOGUE`` below, is this function written out.)"""
    if _is_abstract(eclass):
        return eclass()  # pyecore's own error
    obj = object.__new__(eclass.python_class)
    state = _STATE_TEMPLATE.copy()  # a copy of a small dict is cheaper than building it key by key
    state["_isset"] = InternalSet()
    state["listeners"] = []
    state["_eternal_listener"] = []
    state["_inverse_rels"] = set()
    state["dyn_inst"] = obj
    obj.__dict__ = state
    # EObject._instances.add(obj), so that EClass.allInstances() finds it: the body of CPython's WeakSet.add
    # without its method call, pending removals committed first exactly as it does
    instances = _ALL_INSTANCES
    if instances._pending_removals:
        instances._commit_removals()
    instances.data.add(ref(obj, instances._remove))
    return obj


def is_fresh(obj) -> bool:
    """``obj`` is in no container and no resource and nobody listens to it."""
    return (obj._container is None and obj._eresource is None and not obj.listeners
            and not obj._eternal_listener)


def _conforms(eclass, etype, cache={}) -> bool:  # noqa: B006 - a process-wide memo of class conformance
    key = (id(eclass), id(etype))
    hit = cache.get(key)
    if hit is None:
        hit = cache[key] = eclass is etype or etype in eclass.eAllSuperTypes()
    return hit


class FeaturePlan:
    """How to set one feature of one EClass on a fresh element (computed once per class and feature)."""

    __slots__ = ("feature", "name", "kind", "ptype", "real", "etype", "many", "collection", "containment",
                 "by_type")

    def __init__(self, feature):
        self.feature = feature
        self.name = feature._name
        self.many = feature.many
        etype = feature._eType
        self.etype = etype
        self.real = getattr(etype, "name", "") in ("EDouble", "EFloat")
        self.ptype = None
        self.containment = False
        self.collection = None
        self.by_type = {}  # Python class of a value -> it may be referenced here (see reference_ok)
        if feature.derived or etype is None:
            self.kind = "slow"
        elif feature.is_attribute:
            if isinstance(etype, EEnum):
                self.kind = "enum"
            elif isinstance(etype, EDataType) and etype.eType in _PLAIN_TYPES:
                self.kind = "attribute"
                self.ptype = etype.eType
            else:
                self.kind = "slow"
        elif feature.eOpposite is None:
            self.kind = "reference"
            self.containment = bool(feature.containment)
        else:
            self.kind = "slow"
        if self.many and self.kind != "slow":
            # only the two collection kinds whose storage is known here
            if feature.ordered and feature.unique:
                self.collection = EOrderedSet
            elif feature.ordered:
                self.collection = EList
            else:
                self.kind = "slow"

    def accepts(self, value) -> bool:
        """``value`` may go into this feature without pyecore's checks (False: let pyecore decide)."""
        kind = self.kind
        if kind == "attribute":
            return value.__class__ is self.ptype
        if kind == "enum":
            return getattr(value, "eEnum", None) is self.etype
        if kind == "reference":
            if not isinstance(value, EObject) or not _conforms(value.eClass, self.etype):
                return False
            return not self.containment or is_fresh(value)
        return False

    def reference_ok(self, value) -> bool:
        """``accepts`` of a reference, memoised on the value's Python class (a dynamic EClass's class carries
        its EClass; anything else, EProxy included, is never memoised and takes pyecore's path)."""
        cls = value.__class__
        ok = self.by_type.get(cls)
        if ok is None:
            ec = cls.__dict__.get("eClass")
            ok = self.by_type[cls] = (isinstance(ec, EClass) and issubclass(cls, EObject)
                                      and getattr(ec, "python_class", None) is cls and _conforms(ec, self.etype))
        return ok and (not self.containment or is_fresh(value))

    def coerce(self, value):
        # a pythonic API: 10 means 10.0 for a real-valued attribute
        if self.real and value.__class__ is int:
            return float(value)
        return value


_TABLES: dict = {}  # id(EClass) -> ({feature name: FeaturePlan}, the EClass, kept alive so its id stays unique)


def class_table(eclass) -> dict:
    """The feature plans of ``eclass`` by feature name (built once per class)."""
    entry = _TABLES.get(id(eclass))
    if entry is None:
        table = {f.name: FeaturePlan(f) for f in eclass.eAllStructuralFeatures()}
        entry = _TABLES[id(eclass)] = (table, eclass)
    return entry[0]


def plan_for(eclass, name) -> FeaturePlan | None:
    return class_table(eclass).get(name)


class FreshValue:
    """The holder of a single-valued feature, as pyecore's ``EValue``, in four times less memory.

    pyecore keeps every single-valued feature of an element in an ``EValue`` (owner, feature, value and three flags
    in a ``__dict__`` of its own: 330 bytes). A plan of 100 drones holds about a million of them. This holder keeps
    the same six fields in slots (80 bytes) and *is* an EValue for pyecore: its methods are EValue's own functions,
    so every later get, set, unset, containment move or delete runs pyecore's code unchanged, and pyecore never asks
    a holder for its class (it calls ``_get`` / ``_set`` / ``remove_or_unset`` on whatever the slot holds)."""

    __slots__ = ("owner", "feature", "is_ref", "is_cont", "generic_type", "_value")

    check = PyEcoreValue.check
    _update_container = PyEcoreValue._update_container
    _get = EValue._get
    _set = EValue._set
    remove_or_unset = EValue.remove_or_unset

    def __init__(self, owner, feature, is_ref, is_cont, value):
        self.owner = owner
        self.feature = feature
        self.is_ref = is_ref
        self.is_cont = is_cont
        self.generic_type = None
        self._value = value


def value_of(obj, name):
    """``getattr(obj, name)`` of a model element, for walks over large models: a single-valued feature's holder
    (``FreshValue`` or pyecore's ``EValue``, whose ``_get`` is ``return self._value``) is read directly, a third
    of the cost of pyecore's descriptor; anything else (a list, an unset feature, a proxy) through getattr."""
    holder = obj.__dict__.get(name)
    cls = holder.__class__
    if cls is FreshValue or cls is EValue:
        return holder._value
    return getattr(obj, name)


def set_fresh(obj, plan: FeaturePlan, value) -> bool:
    """Set a single-valued feature of the fresh ``obj``; False when pyecore's setter must do it."""
    kind = plan.kind
    if kind == "attribute":
        if value.__class__ is not plan.ptype:
            if not (plan.real and value.__class__ is int):
                return False
            value = float(value)
        slots = obj.__dict__
        name = plan.name
        if name in slots:
            return False
        feature = plan.feature
        slots[name] = FreshValue(obj, feature, False, False, value)
        obj._isset[feature] = None
        return True
    if value is None or plan.many or not plan.accepts(value):
        return False
    slots = obj.__dict__
    name = plan.name
    if name in slots:
        return False
    feature = plan.feature
    slots[name] = FreshValue(obj, feature, kind == "reference", plan.containment, value)
    obj._isset[feature] = None
    _attach(obj, plan, value)
    return True


def create_fresh(eclass, features: dict):
    """``eclass(**features)`` for a new element: single-valued features set directly (as :func:`set_fresh`),
    lists appended (as :func:`extend_fresh`); what this path cannot take goes through pyecore's setters, which also
    raise pyecore's errors (an unknown feature, a value of a wrong type).

    Runs the maker specialised for the class and these feature names in this order (see :func:`maker_for`), which
    does what :func:`create_generic` does, in straight-line code."""
    keys = tuple(features)
    makers = _MAKERS.get(id(eclass))  # two levels: a nested (id, names) key costs more to hash and compare
    maker = None if makers is None else makers.get(keys)
    if maker is None:
        maker = maker_for(eclass, keys)
    return maker(features)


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
    exec(compile(source, "<flyaq.fresh maker>", "exec"), namespace)  # noqa: S102 - fixed text, see above
    maker = _MAKERS.setdefault(id(eclass), {})[keys] = namespace["make"]
    _made[0] += 1
    return maker


def _attach(obj, plan, value):
    """What pyecore does to the value of a reference: its container for a containment and, for every reference
    with no eOpposite (containments included), the inverse relation."""
    if plan.kind != "reference":
        return
    if plan.containment:
        value._container = obj
        value._containment_feature = plan.feature
    value._inverse_rels.add((obj, plan.feature))


def extend_fresh(obj, plan: FeaturePlan, values) -> bool:
    """Append ``values`` to a many-valued feature of ``obj`` (an element no resource or listener sees yet).

    Returns False, having changed nothing, when pyecore must do it (then call ``getattr(obj, name).extend``)."""
    if not plan.many or plan.collection is None or not is_fresh_owner(obj):
        return False
    # coerce is the identity unless the feature is real-valued
    values = [plan.coerce(v) for v in values] if plan.real else list(values)
    if not _all_accepted(plan, values):
        return False
    if plan.containment and len({id(v) for v in values}) != len(values):
        return False
    slot = obj.__dict__.get(plan.name)
    if slot is None:
        slot = obj.__dict__[plan.name] = ECollection.create(obj, plan.feature)
    if slot.__class__ is not plan.collection:
        return False
    feature = plan.feature
    reference, containment = plan.kind == "reference", plan.containment
    if plan.collection is EOrderedSet:
        items, index = slot.items, slot.map
        for v in values:
            if v not in index:
                index[v] = len(items)
                items.append(v)
                if reference:  # _attach, inlined: a DBS gets its thousands of states and transitions here
                    if containment:
                        v._container = obj
                        v._containment_feature = feature
                    v._inverse_rels.add((obj, feature))
    else:
        list.extend(slot, values)
        if reference:
            for v in values:
                _attach(obj, plan, v)
    obj._isset[feature] = None
    return True


_NOTHING = object()  # no EClass is this


def _all_accepted(plan: FeaturePlan, values) -> bool:
    """``all(plan.accepts(v) for v in values)``; for a reference, accepts' tests written out in the loop (the
    same tests in the same order, without a method call and a dispatch on the kind per value; the memoised
    conformance of a class asked once per run of values of that class)."""
    if plan.kind != "reference":
        return all(plan.accepts(v) for v in values)
    etype, containment = plan.etype, plan.containment
    conforming = _NOTHING  # the last EClass found to conform: a list's values are mostly of one class
    for v in values:
        if not isinstance(v, EObject):
            return False
        eclass = v.eClass
        if eclass is not conforming:
            if not _conforms(eclass, etype):
                return False
            conforming = eclass
        if containment and not (v._container is None and v._eresource is None and not v.listeners
                                and not v._eternal_listener):
            return False
    return True


def is_fresh_owner(obj) -> bool:
    """No listener can see a change of ``obj``: neither it nor its resource has any (its container chain is
    followed to the root, as pyecore's notification does)."""
    if obj.listeners or obj._eternal_listener:
        return False
    root = obj
    while root._container is not None:
        root = root._container
        if not isinstance(root, EObject):
            return False
    res = root._eresource
    return res is None or (not res.listeners and not res._eternal_listener)


@contextmanager
def paused_gc(keep=False):
    """No cyclic garbage collection while a large model is built, loaded or saved.

    Every model element is in reference cycles (container <-> contents), so each of CPython's full collections
    walks every element made so far: building half a million elements triggers dozens of them and the build
    becomes quadratic (measured: the MML2QBL run of 100 drones takes 14 s with the collector, 8 s without).
    Nothing is freed late that matters: the elements made are kept anyway, and collection resumes afterwards."""
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if keep:
            # ``keep``: what was made lives until the process ends (a command line run). Objects made while the
            # collector was off all wait in its youngest generation, so the first collection after it resumes
            # would walk them all (a second after a 100-drone transform); frozen, no collection walks them again.
            gc.freeze()
        if was_enabled:
            gc.enable()
