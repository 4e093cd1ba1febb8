"""The generated specialised steps of the fast XMI writer (:mod:`flyaq.models.writer`), kept safe.

A model of a few hundred thousand elements has only a few dozen shapes (the features set on an element, in
``_isset`` order). The generic loop (:meth:`FastXmiWriter.element_generic`) pays, per feature of every element, a
plan lookup, a dispatch on the plan's kind and the emission of each piece of text; a writer specialised for one
shape runs the features in that order with their kinds decided once and, when every feature is written and every
reference already resolved, emits the element's line in one piece. Writers are generated source compiled once per
*signature* (the kinds of the features in order, e.g. ("num", "num", "cont")): the source holds nothing but fixed
text and numbered local names; every metamodel value (feature names, features, types, the text pieces made of names)
is bound per save as a constant of the writer's closure (``k0``, ``f0``, ``a0`` ...), so no model or metamodel name
(an extension's is untrusted) is ever compiled. ``tests/test_xmi_writer.py`` checks that both paths write the same
bytes and that every source holds only the fixed vocabulary.
"""

from __future__ import annotations

from pyecore.ecore import EBoolean, EBooleanObject, EDataType, EEnumLiteral
from pyecore.valuecontainer import EValue

from .elements import FreshValue, forget_empty_feature
from .xmltext import NotFast, attr_text, element_text

__all__ = ["STEPS", "COMPACT_EVERY", "feature_plan", "writer_source", "writer_builder", "signature_and_constants"]

ECORE_URI = "http://www.eclipse.org/emf/2002/Ecore"
COMPACT_EVERY = 1 << 18  # pieces of the document kept apart before they are joined
_WRITERS: dict = {}  # signature -> the compiled builder of its writers
_MAX_WRITERS = 1024  # beyond this many signatures, elements of a new signature take the generic loop


def feature_plan(feat):
    """How pyecore's _go_across treats ``feat``: (kind, name, many, extra)."""
    if feat.derived or feat.transient:
        return ("skip", None, False, None)
    name = feat._name
    etype = feat._eType
    if hasattr(etype, "eType") and etype.eType is dict:
        raise NotFast
    if feat.is_attribute:
        if (not feat.many and getattr(etype, "eType", None) in (float, int)
                and getattr(etype.to_string, "__func__", None) is EDataType.to_string):
            # a number written as str(value): no character of it needs an escape
            return ("num", name, False, etype.to_string)
        return ("attr", name, feat.many, etype.to_string)
    if feat.eOpposite and feat.eOpposite.containment:
        return ("skip", None, False, None)
    if not feat.containment:
        return ("ref", name, feat.many, "any" if _is_any_element(etype) else None)
    return ("cont", name, feat.many, etype)


def _is_any_element(etype) -> bool:
    """Whether a reference's type is Ecore's EObject: a reference to an element of any metamodel (a trace's)."""
    return getattr(etype, "name", None) == "EObject" and getattr(getattr(etype, "ePackage", None), "nsURI",
                                                                   None) == ECORE_URI


_W_PROLOGUE = """\
def build(S, K, /):
    emit, out, compact, fragments, escapes, xsi_type, id_attrs, has_id_attribute, attr_many, writers, writer_for = S
{unpack}\
    def write(obj, frag, indent, open_tag, /):
{children}\
        slow = False
        od = obj.__dict__
"""

# the value of feature i: its holder read directly (FreshValue or EValue: ``_value``), else pyecore's way
_W_FETCH = """\
        try:
            h = od[k_I_]
        except KeyError:
            h = None
        c = h.__class__
        if c is _FreshValue or c is _EValue:
            v = h._value
        elif h is None:
            v = getattr(obj, k_I_)
        else:
            v = h._get()
"""

# the text of an attribute, escaped (memoised: state names, task names and literals repeat thousands of times)
_W_ESCAPED = """\
            if v.__class__ is str:
                e = escapes.get(v)
                if e is None:
                    e = _attr_text(v)
                    if len(escapes) < 65536:
                        escapes[v] = e
                r_I_ = e
            else:
                r_I_ = f"{v}"
"""

# a contained element: its fragment, and its tag (with the xsi:type of a class other than the feature's type,
# memoised by class in T<i>); the fragment ends with the element's index in a list (J), nothing for a single value
_W_CHILD = """\
    c = v.eClass
    e = T_I_.get(c)
    if e is None:
        e = T_I_[c] = t_I_ if x_I_ is c or x_I_ == c else f'{t_I_} xsi:type="{xsi_type(c)}"'
    fragments[id(v)] = h = f"{frag}{p_I_}J"
    children.append((None, v, h, e, q_I_))
"""


def _indented(text: str, spaces: int) -> str:
    return "".join(" " * spaces + line + "\n" for line in text.splitlines())


# a single-valued feature holding None: unset (not written), and the element takes the slow path
_W_UNSET = """\
            del obj._isset[f_I_]
            r_I_ = None
            slow = True
"""

# Each step leaves in r<i> what its feature writes. A single-valued attribute or reference (a "value" step): the
# text between the quotes of ' name="..."' (a number: the number, written with str), None for nothing (its feature
# unset: the element then takes the slow path), or (target, False) to resolve at the end. Any other step: its whole
# text ("" for none), or (targets, True) to resolve at the end.
_W_VALUE_STEPS = ("num", "attr", "attr_str", "attr_bool", "ref")
STEPS = {
    "skip": """\
        _forget_empty_feature(obj, f_I_)
        r_I_ = ""
""",
    # a number written as str(value); anything else through the type's to_string
    "num": _W_FETCH + """\
        c = v.__class__
        if c is float or c is int:
            r_I_ = v
        elif v is not None:
            v = x_I_(v)
            r_I_ = _attr_text(v) if v.__class__ is str else f"{v}"
        else:
""" + _W_UNSET,
    "attr": _W_FETCH + """\
        if v is None:
""" + _W_UNSET + """\
        else:
            v = x_I_(v)
""" + _W_ESCAPED,
    # EDataType's own to_string, str(value): a str is its own text, a bool one of two, a literal its name
    # (memoised by literal in T<i>)
    "attr_str": _W_FETCH + """\
        c = v.__class__
        if c is bool:
            r_I_ = y_I_ if v else z_I_
        elif c is _EEnumLiteral and v in T_I_:
            r_I_ = T_I_[v]
        elif v is None:
""" + _W_UNSET + """\
        else:
            w = v  # the value itself: a literal's text is memoised by literal
            v = v if c is str else x_I_(v)
""" + _W_ESCAPED + """\
            if c is _EEnumLiteral:
                T_I_[w] = r_I_
""",
    # pyecore's EBoolean (EBooleanObject) to_string: a bool is one of two texts
    "attr_bool": _W_FETCH + """\
        if v is True:
            r_I_ = y_I_
        elif v is False:
            r_I_ = z_I_
        elif v is None:
""" + _W_UNSET + """\
        else:
            v = x_I_(v)
""" + _W_ESCAPED,
    "attrs": _W_FETCH + """\
        if v is None or not len(v):
            del obj._isset[f_I_]
            r_I_ = ""
        else:
            r_I_ = attr_many(k_I_, x_I_, v, children)
""",
    "ref": _W_FETCH + """\
        if v is None:
""" + _W_UNSET + """\
        else:
            e = fragments.get(id(v))
            if e is not None:
                c = v.eClass
                h = id_attrs.get(c)
                if h is None:
                    h = has_id_attribute(c)
            if e is not None and not h:
                r_I_ = e
            else:
                r_I_ = (v, False)
                slow = True
""",
    "refs": _W_FETCH + """\
        if v is None or not len(v):
            del obj._isset[f_I_]
            r_I_ = ""
        else:
            r_I_ = (v, True)
            slow = True
""",
    "cont": _W_FETCH + """\
        r_I_ = ""
        if v is None:
            del obj._isset[f_I_]
        else:
""" + _indented(_W_CHILD.replace("J", ""), 8),
    "conts": _W_FETCH + """\
        r_I_ = ""
        if v is None or not len(v):
            del obj._isset[f_I_]
        else:
            for j, v in enumerate(v):
""" + _indented(_W_CHILD.replace("J", "{j}"), 12),
}

# the slow path's text of one feature, piece by piece
_W_SLOW_VALUE = """\
            if r_I_ is not None:
                if r_I_.__class__ is tuple:
                    emit(a_I_)
                    emit(r_I_)
                    emit('"')
                else:
                    emit(f'{a_I_}{r_I_!s}"')
"""
_W_SLOW_PIECE = """\
            if r_I_.__class__ is tuple:
                emit(a_I_)
                emit(r_I_)
                emit('"')
            elif r_I_:
                emit(r_I_)
"""

# the element's text: in one piece when every feature is written and every reference resolved, else piece by
# piece; then its children, each child's writer found by its shape here
_W_EPILOGUE = """\
        if slow or indent is None:
            if indent is not None:
                emit(indent)
            emit(open_tag)
{slow}\
            if indent is None:
                emit(' xmi:version="2.0"')  # lxml puts the root's xmi:version after its features
                indent = ""
            if not children:
                emit("/>\\n")
                return True
            emit(">\\n")
        elif not children:
            emit(f'{{indent}}{{open_tag}}{fs}/>\\n')
            return True
        else:
            emit(f'{{indent}}{{open_tag}}{fs}>\\n')
        if len(out) > _COMPACT_EVERY:  # (checked before an element's children, not before each element)
            compact()
        inner = indent + "  "
        for c, v, h, e, q in children:
            if c is None:
                k = tuple(v._isset)
                w = writers.get(k)
                if w is None:
                    w = writer_for(k)
                if not w(v, h, inner, e):
                    emit(f"{{inner}}{{q}}")
            else:
                emit(f"{{inner}}<{{v}}>{{_element_text(h)}}</{{v}}>\\n")
        return False
    return write
"""

# the names one feature's constants take in the closure, by position in K
_W_CONSTANTS = ("k", "f", "x", "a", "t", "p", "q", "T", "y", "z")
_W_HAS_CHILDREN = ("attrs", "cont", "conts")


def writer_source(signature: tuple) -> str:
    """The source of the builder of writers for elements whose set features have these kinds, in this order.
    Nothing in it comes from a metamodel: only the kinds (a fixed vocabulary) choose the text."""
    n = len(signature)
    unpack = "".join(f"    {', '.join(f'{c}{i}' for c in _W_CONSTANTS)}, = K[{i}]\n" for i in range(n))
    with_children = any(kind in _W_HAS_CHILDREN for kind in signature)
    steps = "".join(STEPS[kind].replace("_I_", str(i)) for i, kind in enumerate(signature))
    slow = "".join((_W_SLOW_VALUE if kind in _W_VALUE_STEPS else _W_SLOW_PIECE).replace("_I_", str(i))
                   for i, kind in enumerate(signature))
    fast = "".join(f'{{a{i}}}{{r{i}!s}}"' if kind in _W_VALUE_STEPS else f"{{r{i}}}"
                   for i, kind in enumerate(signature))
    epilogue = _W_EPILOGUE.format(slow=slow, fs=fast)
    if not with_children:
        epilogue = epilogue.replace("not children", "True")
    return (_W_PROLOGUE.format(unpack=unpack, children="        children = []\n" if with_children else "")
            + steps + epilogue)


def writer_builder(signature: tuple):
    """The compiled builder for ``signature`` (made once and cached), or None when the cache is full."""
    builder = _WRITERS.get(signature)
    if builder is None:
        if len(_WRITERS) >= _MAX_WRITERS:
            return None
        namespace = {"_FreshValue": FreshValue, "_EValue": EValue, "_EEnumLiteral": EEnumLiteral,
                     "_attr_text": attr_text, "_element_text": element_text,
                     "_forget_empty_feature": forget_empty_feature, "_COMPACT_EVERY": COMPACT_EVERY}
        source = writer_source(signature)
        exec(compile(source, "<flyaq.models writer>", "exec"), namespace)  # noqa: S102 - fixed text, see above
        builder = _WRITERS[signature] = namespace["build"]
    return builder


def signature_and_constants(feat, plan) -> tuple:
    """(the kind of ``feat``'s step, its constants in _W_CONSTANTS order) for its plan from :func:`feature_plan`.
    The constants are made for this save (``T``, the tags of contained elements by class, is filled as it goes)."""
    kind, name, many, extra = plan
    if kind == "skip":
        return "skip", (None, feat) + (None,) * (len(_W_CONSTANTS) - 2)
    bools = (None, None)
    if kind == "num":
        code = "num"
    elif kind == "attr" and not many and getattr(extra, "__func__", None) is EDataType.to_string:
        code = "attr_str"
        bools = (attr_text(extra(True)), attr_text(extra(False)))
    elif kind == "attr" and not many and (extra is EBoolean.to_string or extra is EBooleanObject.to_string):
        code = "attr_bool"
        bools = (attr_text(extra(True)), attr_text(extra(False)))
    else:
        code = kind + ("s" if many else "")
    return code, (name, feat, extra, f' {name}="', f"<{name}", f"/@{name}." if many else f"/@{name}",
                  f"</{name}>\n", {}, *bools)
