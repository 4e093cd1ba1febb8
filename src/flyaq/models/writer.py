"""The fast XMI writer: the bytes pyecore's ``XMIResource.save`` writes, written as text.

pyecore's save spends most of its time in per-element Python overhead (each reference path is found by a linear
``index`` in its parent list, every reference looks for an iD attribute among all the class's attributes).
:class:`FastXmiWriter` writes, as text, the very document pyecore's lxml tree serialises to for a one-root resource --
same tags, attributes in the same order (features in ``_isset`` order), the same xsi:type and namespace prefixes, the
same ``//@behaviours.0/@states.3`` paths, lxml's escapes and pretty print -- so the bytes are the same
(``tests/test_xmi_fast.py`` compares them). A reference to an element of another saved resource (a trace's, typed
ecore:EObject) is written as pyecore writes it, ``<sources href="mission.xmi#//@swarm/@drones.0" xsi:type=...>``,
by the generic loop. Anything else (several roots, a proxy, an element of no resource, iD attributes, map entries,
unset values) makes :func:`fast_xmi_bytes` return None: pyecore saves it. Elements of a shape seen before are
written by the specialised steps of :mod:`flyaq.models.writersteps`.

:data:`FAST_XMI` is False with the fast paths off (``FLYAQ_FAST=0``, :mod:`flyaq.models.switch`): every model is
then saved by pyecore.
"""

from __future__ import annotations

from pyecore.ecore import EProxy
from pyecore.resources import resource as pyecore_resource
from pyecore.resources import xmi as pyecore_xmi
from pyecore.valuecontainer import EValue

from . import writersteps
from .elements import FreshValue, forget_empty_feature
from .switch import FAST
from .writersteps import COMPACT_EVERY, feature_plan, signature_and_constants
from .xmltext import NotFast, attr_text, element_text

__all__ = ["FAST_XMI", "FastXmiWriter", "fast_xmi_bytes"]

FAST_XMI = FAST  # read by ModelSet.save at every save (tests turn it off to compare with pyecore's bytes)
_XSI_URL = pyecore_xmi.XSI_URL
_XMI_URL = pyecore_xmi.XMI_URL
_MAX_SHAPES = 4096  # beyond this many shapes in one save, elements of a new shape take the generic loop


def fast_xmi_bytes(res):
    """The bytes pyecore would write for ``res`` (SERIALIZE_DEFAULT_VALUES, lxml's pretty print), or None when the
    resource is out of this writer's scope (several roots, UUIDs, proxies, ID attributes...)."""
    try:
        return FastXmiWriter(res).document()
    except NotFast:
        return None


class FastXmiWriter:
    """One save of one resource. The document is a list of strings and, for references not resolved yet,
    ``(target or targets, many)`` pieces resolved once every element has its fragment."""

    def __init__(self, res):
        if len(res.contents) != 1 or res.use_uuid:
            raise NotFast
        self.res = res
        self.root = root = res.contents[0]
        self.plans = {}  # feature -> feature_plan(feature)
        self.prefixes, self.reverse = {}, {}  # namespace prefix <-> URI, in pyecore's order of registration
        self.type_names = {}  # id(EClass) -> its xsi:type
        self.tops = {id(root): None}  # id(element) -> the root above it, None for this resource's root
        self.alive = [root]  # keeps the elements of ``tops`` alive while their ids are keys
        self.external = ExternalFragments()
        self.relative = {}  # id(resource) -> its URI relative to this resource's
        self.fragments = {id(root): "/"}  # id(object) -> URI fragment, for every serialised object
        self.out = []
        self.emit = self.out.append
        self.id_attrs = {}  # EClass -> whether it has an iD attribute
        self.escapes = {}  # attribute text -> its escaped form
        self.writers = {}  # tuple of an element's set features (its shape) -> this save's writer for that shape

    # -- the document ------------------------------------------------------------------------------------------
    def document(self) -> bytes:
        """The whole file's bytes."""
        root = self.root
        root_pkg = root.eClass.ePackage
        self.register(root_pkg.nsPrefix, root_pkg.nsURI)
        root_name = f"{root_pkg.nsPrefix}:{root.eClass.name}" if root_pkg.nsURI else root.eClass.name
        root_closed = self.element(root, "/", None, None)
        nsmap = {"xmi": _XMI_URL}
        nsmap.update(self.prefixes)
        decls = "".join(f' xmlns:{k}="{attr_text(v)}"' for k, v in nsmap.items())
        out = self.out
        out[0] = f"<?xml version='1.0' encoding='UTF-8'?>\n<{root_name}{decls}"
        if not root_closed:
            out.append(f"</{root_name}>\n")
        path_of = self.path_of
        parts = []
        for piece in out:
            if piece.__class__ is tuple:
                value, many = piece
                parts.append(" ".join(path_of(x) for x in value) if many else path_of(value))
            else:
                parts.append(piece)
        return "".join(parts).encode("utf-8")

    def compact(self):
        """Join the pieces between unresolved references into one string per run: a large model is millions of
        small pieces, which hold a fifth of the memory as the document grows (out[0] is the root's tag, filled in
        at the end). The list stays the same object: ``emit`` keeps appending to it."""
        out = self.out
        merged, run = [out[0]], []
        for piece in out[1:]:
            if piece.__class__ is str:
                run.append(piece)
            else:
                if run:
                    merged.append("".join(run))
                    run = []
                merged.append(piece)
        if run:
            merged.append("".join(run))
        out[:] = merged

    # -- names and paths ---------------------------------------------------------------------------------------
    def register(self, prefix, uri):
        """Give ``uri`` a namespace prefix, as pyecore does (``prefix_N`` when the prefix is taken)."""
        prefixes, reverse = self.prefixes, self.reverse
        if uri in reverse:
            return
        if prefix not in prefixes:
            prefixes[prefix] = uri
            reverse[uri] = prefix
            return
        same = [x for x in prefixes if x.startswith(prefix)]
        prefix = f"{prefix}_{len(same)}"
        prefixes[prefix] = uri
        reverse[uri] = prefix

    def xsi_type(self, eclass):
        """``prefix:ClassName`` of ``eclass`` (its package registered), memoised."""
        key = id(eclass)
        name = self.type_names.get(key)
        if name is None:
            pkg = eclass.ePackage
            self.register(pkg.nsPrefix, pkg.nsURI)
            name = self.type_names[key] = f"{self.reverse[pkg.nsURI]}:{eclass.name}"
        self.prefixes["xsi"] = _XSI_URL
        return name

    def href_type(self, eclass):
        """The xsi:type of an href, registered as pyecore's _add_explicit_type does (xsi first, then the package)."""
        self.prefixes["xsi"] = _XSI_URL
        return self.xsi_type(eclass)

    def has_id_attribute(self, eclass):
        has_id = self.id_attrs.get(eclass)
        if has_id is None:
            has_id = self.id_attrs[eclass] = pyecore_resource.Resource.get_id_attribute(eclass) is not None
        return has_id

    def top_of(self, obj):
        """The root above ``obj`` (None: this resource's root), memoised."""
        tops = self.tops
        chain = []
        cur = obj
        while id(cur) not in tops:
            if type(cur) is EProxy:
                raise NotFast  # an unresolved proxy: pyecore writes its path
            chain.append(cur)
            up = cur._container
            if up is None or not hasattr(up, "eClass"):
                tops[id(cur)] = cur  # another root
                break
            cur = up
        top = tops[id(cur)]
        for element in chain:
            tops[id(element)] = top
        self.alive.extend(chain)
        return top

    def split_by_resource(self, values):
        """(the values inside this resource, the values of other resources)."""
        inside, outside = [], []
        for v in values:
            (inside if id(v) in self.fragments or self.top_of(v) is None else outside).append(v)
        return inside, outside

    def href_of(self, target):
        """``other.xmi#//@a.0/@b`` for an element of another resource, as pyecore's _build_path_from writes it."""
        other = self.top_of(target)._eresource
        res = self.res
        if other is None or other is res or other.use_uuid or self.has_id_attribute(target.eClass):
            raise NotFast  # no file to name, or named by an id: pyecore's business
        uri = self.relative.get(id(other))
        if uri is None:
            uri = self.relative[id(other)] = res.uri.relative_from_me(other.uri)
            self.alive.append(other)
        return f"{uri}#{self.external.get(target, other)}"

    def path_of(self, target):
        """The fragment of an element of this resource (for a reference resolved at the end)."""
        f = self.fragments.get(id(target))
        if f is None:
            raise NotFast  # outside this resource, a proxy, a class: pyecore's business
        if self.has_id_attribute(target.eClass):
            raise NotFast
        return f

    # -- elements ----------------------------------------------------------------------------------------------
    def element(self, obj, frag, indent, open_tag):
        """Write ``obj`` with the writer of its shape; True if it closed itself."""
        shape = tuple(obj._isset)
        write = self.writers.get(shape)
        if write is None:
            write = self.writer_for(shape)
        return write(obj, frag, indent, open_tag)

    def writer_for(self, shape):
        """The writer of elements whose set features are ``shape`` (in ``_isset`` order): ``write(obj, frag,
        indent, open_tag)`` does what :meth:`element_generic` does for such an element, in straight-line code."""
        writers, plans = self.writers, self.plans
        if len(writers) >= _MAX_SHAPES:
            return self.element_generic
        signature, constants = [], []
        for feat in shape:
            plan = plans.get(feat)
            if plan is None:
                plan = plans[feat] = feature_plan(feat)
            if plan[0] == "ref" and plan[3] == "any":
                # a reference to any element (a trace's): its targets are in other resources, whose hrefs only
                # the generic loop writes (the specialised ones resolve inside the resource or leave it to pyecore)
                writers[shape] = self.element_generic
                return self.element_generic
            code, values = signature_and_constants(feat, plan)
            signature.append(code)
            constants.append(values)
        builder = writersteps.writer_builder(tuple(signature))
        if builder is None:
            write = self.element_generic
        else:
            write = builder((self.emit, self.out, self.compact, self.fragments, self.escapes, self.xsi_type,
                             self.id_attrs, self.has_id_attribute, self.attr_many, writers, self.writer_for),
                            tuple(constants))
        writers[shape] = write
        return write

    def attr_many(self, name, to_string, value, children):
        """A many-valued attribute: the text of one attribute of its values joined by spaces, or (when a value is
        empty or holds a space) "" and one child element of text per value."""
        strings, special = [], False
        for v in value:
            text = None if v is None else to_string(v)
            if not text or any(x.isspace() for x in text):
                special = True
            strings.append(text)
        if special:
            for text in strings:
                if text is None:
                    raise NotFast
                children.append(("text", name, text, None, None))
            return ""
        return f' {name}="{attr_text(" ".join(strings))}"'

    def element_generic(self, obj, frag, indent, open_tag):
        """Append ``obj``'s element: ``open_tag`` is ``'<name'`` (with its xsi:type) at ``indent`` (None: the
        root, whose tag and namespace declarations are known only at the end). True if it closed itself.
        The reference the specialised writers (see writer_for) reproduce, and the path of a shape none is made
        for."""
        emit = self.emit
        if len(self.out) > COMPACT_EVERY:
            self.compact()
        if indent is not None:
            emit(indent)  # (a writer writes its own indentation)
        emit(open_tag)
        children = self._generic_features(obj, frag)
        if indent is None:
            emit(' xmi:version="2.0"')  # lxml puts the root's xmi:version after its features
            indent = ""
        if not children:
            emit("/>\n")
            return True
        emit(">\n")
        inner = indent + "  "
        for c in children:
            if c[0] == "obj":
                if not self.element(c[1], c[2], inner, c[3]):
                    emit(f"{inner}</{c[4]}>\n")
            elif c[0] == "href":
                emit(f'{inner}<{c[1]} href="{attr_text(c[2])}" xsi:type="{c[3]}"/>\n')
            else:
                emit(f"{inner}<{c[1]}>{element_text(c[2])}</{c[1]}>\n")
        return False

    def _generic_features(self, obj, frag):
        """Emit the attributes of ``obj``'s tag; return its children: ("obj", child, frag, tag, name),
        ("text", name, text, None, None), ("href", name, href, type, None)."""
        emit, plans, fragments = self.emit, self.plans, self.fragments
        children = []
        isset = obj._isset
        od = obj.__dict__
        for feat in list(isset):
            plan = plans.get(feat)
            if plan is None:
                plan = plans[feat] = feature_plan(feat)
            kind, name, many, extra = plan
            if kind == "skip":
                forget_empty_feature(obj, feat)
                continue
            holder = od.get(name)
            if holder is None:
                value = getattr(obj, name)
            elif holder.__class__ is FreshValue or holder.__class__ is EValue:
                value = holder._value
            else:
                value = holder._get()
            if kind == "num":
                cls = value.__class__
                if cls is float or cls is int:
                    emit(f' {name}="{value!s}"')
                    continue
                if value is not None:
                    text = extra(value)
                    emit(f' {name}="{attr_text(text) if text.__class__ is str else text}"')
                    continue
            # forget_empty_features: an emptied list or None is unset, not written
            if value is None or (many and not len(value)):
                del isset[feat]
                continue
            if kind == "attr":
                self._generic_attribute(name, many, extra, value, children)
            elif kind == "ref":
                # a target already written (a transition's states, a hover's messages) is resolved at once,
                # the others once the whole document is known
                target_frag = None if many else fragments.get(id(value))
                if target_frag is not None and not self.has_id_attribute(value.eClass):
                    emit(f' {name}="{target_frag}"')
                    continue
                inside, outside = self.split_by_resource(value if many else (value,))
                if inside:
                    emit(f' {name}="')
                    emit((inside, True) if many else (value, False))
                    emit('"')
                # as pyecore: each element of another resource is a child element <name href=... xsi:type=.../>
                # in feature order (the trace's sources and targets)
                for target in outside:
                    children.append(("href", name, self.href_of(target), self.href_type(target.eClass), None))
            else:
                for i, child in enumerate(value if many else (value,)):
                    ceclass = child.eClass
                    same = extra is ceclass or extra == ceclass
                    tag = f"<{name}" if same else f'<{name} xsi:type="{self.xsi_type(ceclass)}"'
                    cfrag = f"{frag}/@{name}.{i}" if many else f"{frag}/@{name}"
                    fragments[id(child)] = cfrag
                    children.append(("obj", child, cfrag, tag, name))
        return children

    def _generic_attribute(self, name, many, to_string, value, children):
        """Emit an attribute that is set and not a plain number."""
        if many:
            text = self.attr_many(name, to_string, value, children)
            if text:
                self.emit(text)
            return
        text = to_string(value)
        if text.__class__ is str:
            # state names, task names and literals repeat across thousands of elements: escaped once each
            escapes = self.escapes
            escaped = escapes.get(text)
            if escaped is None:
                escaped = attr_text(text)
                if len(escapes) < 65536:
                    escapes[text] = escaped
            self.emit(f' {name}="{escaped}"')
        else:
            self.emit(f' {name}="{text}"')


class ExternalFragments:
    """``obj.eURIFragment()`` of elements of other resources, which a model refers to by href. pyecore finds an
    element's index with a linear search of its parent's list (quadratic over a large model); here the index comes
    from the ordered set's own map and every fragment computed on the way up is remembered."""

    def __init__(self):
        self._cache: dict = {}  # id(element) -> fragment
        self._alive: list = []  # keeps the elements alive while their ids are keys

    def get(self, obj, resource):
        chain = []
        cur = obj
        while id(cur) not in self._cache:
            container = cur._container
            if container is None or not hasattr(container, "eClass"):
                # a root: "/", or "/N" in a resource of several roots (as pyecore)
                roots = resource.contents
                self._remember(cur, "/" if len(roots) == 1 else f"/{roots.index(cur)}")
                break
            chain.append(cur)
            cur = container
        for element in reversed(chain):
            parent = element._container
            feature = element._containment_feature
            segment = f"@{feature.name}"
            if feature.many:
                segment += f".{parent.eGet(feature).index(element)}"
            self._remember(element, f"{self._cache[id(parent)]}/{segment}")
        return self._cache[id(obj)]

    def _remember(self, element, fragment):
        self._cache[id(element)] = fragment
        self._alive.append(element)
