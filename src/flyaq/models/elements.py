"""Fresh model elements: what pyecore's setters do, without what a fresh element cannot need.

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

This module holds the element state and the checks; :mod:`flyaq.models.makers` the makers built on them. With the
fast paths off (:mod:`flyaq.models.switch`: ``FLYAQ_FAST=0``) :func:`new_element` is ``eclass()``,
:func:`set_fresh` and :func:`extend_fresh` decline (their callers then run pyecore's setters) and
:func:`value_of` is ``getattr``.
"""

from __future__ import annotations

from weakref import ref

from pyecore.ecore import EClass, EDataType, EEnum, EObject
from pyecore.innerutils import InternalSet
from pyecore.valuecontainer import ECollection, EList, EOrderedSet, EValue, PyEcoreValue

from .switch import FAST

__all__ = ["new_element", "value_of", "FeaturePlan", "FreshValue", "class_table", "plan_for", "set_fresh",
           "extend_fresh", "is_fresh", "is_fresh_owner", "forget_empty_features", "forget_empty_feature"]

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
    (A maker's prologue, ``_PROLOGUE`` in :mod:`flyaq.models.makers`, is this function written out.)"""
    if not FAST or _is_abstract(eclass):
        return eclass()  # the plain path, or pyecore's own error for an abstract class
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


def _value_of_fast(obj, name):
    """``getattr(obj, name)`` of a model element, for walks over large models: a single-valued feature's holder
    (``FreshValue`` or pyecore's ``EValue``, whose ``_get`` is ``return self._value``) is read directly, a third
    of the cost of pyecore's descriptor; anything else (a list, an unset feature, a proxy) through getattr."""
    holder = obj.__dict__.get(name)
    cls = holder.__class__
    if cls is FreshValue or cls is EValue:
        return holder._value
    return getattr(obj, name)


def _value_of_plain(obj, name):
    """``getattr(obj, name)``: :func:`value_of` with the fast paths off."""
    return getattr(obj, name)


# chosen once: value_of runs millions of times in the walks over a large plan
value_of = _value_of_fast if FAST else _value_of_plain


def set_fresh(obj, plan: FeaturePlan, value) -> bool:
    """Set a single-valued feature of the fresh ``obj``; False when pyecore's setter must do it."""
    if not FAST:
        return False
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
    if not FAST or not plan.many or plan.collection is None or not is_fresh_owner(obj):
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


def forget_empty_features(obj):
    """pyecore writes every feature ever set: an emptied list as the text 'EOrderedSet()' and None as xsi:nil.
    Unset them, so the file says what the model holds."""
    for feat in list(obj._isset):
        forget_empty_feature(obj, feat)


def forget_empty_feature(obj, feat):
    """:func:`forget_empty_features` of one feature."""
    try:
        value = obj.eGet(feat)
    except Exception:
        return
    if value is None or (feat.many and len(value) == 0):
        obj._isset.pop(feat, None)
