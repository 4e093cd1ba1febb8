"""Metamodels and XMI input/output.

Every metamodel, core or extension, is loaded dynamically from its ``.ecore`` file; no generated static classes are
used (see the README's architecture section for why). All XML goes through one hardened lxml parser: no DTD is
loaded, no entity is resolved or expanded, no network is touched.
"""

from __future__ import annotations

import hashlib
import os
import re
import tempfile
from importlib import resources as importlib_resources
from pathlib import Path

from lxml import etree
from pyecore.ecore import EBoolean, EBooleanObject, EDataType, EEnumLiteral, ENamedElement, EPackage, EProxy
from pyecore.valuecontainer import EValue
from pyecore.resources import ResourceSet, URI
from pyecore.resources import resource as pyecore_resource
from pyecore.resources import xmi as pyecore_xmi
from pyecore.resources.xmi import XMIOptions

from . import xmiread
from .errors import ModelError, ValidationFailed
from .fresh import FreshValue, create_fresh, extend_fresh, paused_gc, plan_for

__all__ = [
    "CORE_METAMODELS",
    "metamodel_path",
    "ModelSet",
    "atomic_write",
    "atomic_write_text",
    "SAFE_PARSER",
]

CORE_METAMODELS = ("mml", "qbl", "divide", "appr", "cover", "trace")

# One parser for all model files. resolve_entities=False keeps entity references unexpanded, load_dtd=False and
# no_network=True stop any external fetch, huge_tree=False keeps libxml2's amplification limits.
SAFE_PARSER = etree.XMLParser(
    resolve_entities=False, load_dtd=False, no_network=True, huge_tree=False, remove_comments=False
)


# Model files larger than this are refused before parsing (the largest real mission is a few hundred kilobytes).
MAX_MODEL_BYTES = 64 * 1024 * 1024


def _refuse_doctype():
    return ModelError("a DOCTYPE is not allowed in a model file (entities are never expanded)")


def _safe_parse(source, parser=None):
    """Replacement for the ``parse`` pyecore's XMI reader calls: parse with SAFE_PARSER and refuse any DTD.

    The bytes are read (at most MAX_MODEL_BYTES) and a DOCTYPE is refused before libxml2 sees them, so no entity
    declaration is ever processed; the check after parsing catches the same in encodings the byte scan cannot read.
    """
    data = source.read(MAX_MODEL_BYTES + 1) if hasattr(source, "read") else Path(source).read_bytes()
    if len(data) > MAX_MODEL_BYTES:
        raise ModelError(f"model file larger than {MAX_MODEL_BYTES // (1024 * 1024)} MiB")
    if b"<!DOCTYPE" in data.upper() or b"<!ENTITY" in data.upper():
        raise _refuse_doctype()
    tree = etree.ElementTree(etree.fromstring(data, SAFE_PARSER))
    if tree.docinfo.internalDTD is not None or tree.docinfo.doctype:
        raise _refuse_doctype()
    _check_context_size(tree)
    return tree


# A mission's context holds at most this many no-fly zones and obstacles. Each costs validation and planning
# (loading, projection, footprints, visibility graphs) whether or not it is near a task; the largest real missions
# have a few hundred, and 165,000 far-away zones (35 MB, under the size cap) took 97 s to validate and exhausted
# memory in transform. Counted on the parsed XML, before any model element is built: refused in about a second.
MAX_CONTEXT_ZONES = 10_000


def _check_context_size(tree):
    root = tree.getroot()
    missions = [root] if etree.QName(root).localname == "Mission" else [
        c for c in root if isinstance(c.tag, str) and etree.QName(c).localname == "Mission"]
    for mission in missions:
        for ctx in mission.iterchildren("context"):
            zones = sum(1 for c in ctx.iterchildren("noFlyZones", "obstacles"))
            if zones > MAX_CONTEXT_ZONES:
                raise ModelError(f"line {ctx.sourceline}: <context> holds {zones:,} no-fly zones and obstacles, more "
                                 f"than the limit of {MAX_CONTEXT_ZONES:,}")


class _LocalFileURI(URI):
    """A URI pyecore may open only if it names a regular local file: no network, no devices, no pipes."""

    def create_instream(self):
        if self.protocol not in (None, "file"):
            raise ModelError(f"{self.plain}: only local model files can be referenced")
        local = self.normalize()
        if not os.path.isfile(local):
            raise ModelError(f"{self.plain}: not a regular file")
        return super().create_instream()


class _LocalOnlyConverter:
    """Routes every URI pyecore resolves on its own (cross-document references, schemaLocation) to _LocalFileURI."""

    @staticmethod
    def can_handle(uri):
        return True

    @staticmethod
    def convert(uri):
        return _LocalFileURI(uri.plain)


# pyecore fetches http(s) references with urllib by default: never follow a model file onto the network.
pyecore_resource.global_uri_converter[:] = [
    c for c in pyecore_resource.global_uri_converter if c is not pyecore_resource.HttpURIConverter
]
pyecore_resource.global_uri_converter.insert(0, _LocalOnlyConverter)

# pyecore's XMIResource.load calls the module-level name ``parse``; pointing it at the hardened parser makes every
# XMI and .ecore file loaded in this process safe, including the ones pyecore loads itself for cross references.
pyecore_xmi.parse = _safe_parse


def metamodel_path(name: str) -> Path:
    """Path of a bundled metamodel: ``mml`` -> ``.../metamodels/mml.ecore``; ``extensions/monitoring`` too."""
    base = importlib_resources.files("flyaq.metamodels")
    return Path(str(base.joinpath(f"{name}.ecore")))


def _describe_xml_error(path, exc) -> str:
    msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    msg = re.sub(r"\s*\(<string>, line \d+\)$", "", msg)
    return f"{path}: not a well-formed model file: {msg}"


class ModelSet:
    """A pyecore ResourceSet with the core metamodels (and any extension metamodels) registered.

    >>> ms = ModelSet()
    >>> ms.mml.getEClassifier("Mission").name
    'Mission'
    """

    def __init__(self):
        self.rset = ResourceSet()
        self.packages: dict[str, EPackage] = {}
        self.metamodel_files: dict[str, Path] = {}
        self._classes: dict = {}  # (package, class name) -> EClass, cleared when a metamodel is registered
        for name in CORE_METAMODELS:
            self.register_metamodel(metamodel_path(name))

    # -- metamodels ---------------------------------------------------------------------------------------
    def register_metamodel(self, path) -> EPackage:
        path = Path(path).resolve()
        try:
            res = self.rset.get_resource(URI(str(path)))
        except ModelError:
            raise
        except (etree.XMLSyntaxError, OSError) as exc:
            raise ModelError(_describe_xml_error(path, exc)) from None
        except Exception as exc:  # pyecore raises bare exceptions on unknown classifiers
            raise ModelError(f"{path}: cannot load metamodel: {exc}") from None
        if not res.contents or not isinstance(res.contents[0], EPackage):
            raise ModelError(f"{path}: not an Ecore metamodel")
        pkg = res.contents[0]
        _check_names(path, pkg)
        self._classes.clear()
        self.rset.metamodel_registry[pkg.nsURI] = pkg
        self.packages[pkg.name] = pkg
        self.metamodel_files[pkg.name] = path
        return pkg

    def package(self, name: str) -> EPackage:
        return self.packages[name]

    @property
    def mml(self) -> EPackage:
        return self.packages["mml"]

    @property
    def qbl(self) -> EPackage:
        return self.packages["qbl"]

    def eclass(self, package: str, class_name: str):
        key = (package, class_name)
        cls = self._classes.get(key)
        if cls is None:
            cls = self.packages[package].getEClassifier(class_name)
            if cls is None:
                raise KeyError(f"{package}!{class_name}")
            self._classes[key] = cls
        return cls

    def create(self, package: str, class_name: str, /, **features):
        """Instantiate ``package!class_name`` and set the given features; lists are extended.

        The element is new, so most assignments take :mod:`flyaq.fresh`'s direct path; the rest (and every value
        of a wrong type, which pyecore then refuses with its own error) go through pyecore's setters."""
        return create_fresh(self.eclass(package, class_name), features)

    def extend(self, obj, feature: str, values):
        """``getattr(obj, feature).extend(values)``, directly while no listener can see ``obj``."""
        plan = plan_for(obj.eClass, feature)
        values = list(values)
        if plan is None or not extend_fresh(obj, plan, values):
            getattr(obj, feature).extend(values)

    # -- models -------------------------------------------------------------------------------------------
    def load(self, path):
        """Load an XMI model and return its first root. Every failure is a one-line ModelError."""
        path = Path(path)
        if not path.is_file():
            raise ModelError(f"{path}: no such file")
        uri = URI(str(path.resolve()))
        try:
            with paused_gc():
                res = self._read_fast(path, uri) or self.rset.get_resource(uri)
        except ModelError as exc:
            raise ModelError(f"{path}: {exc}") from None
        except etree.XMLSyntaxError as exc:
            raise ModelError(_describe_xml_error(path, exc)) from None
        except KeyError as exc:
            raise ModelError(f"{path}: unknown metamodel or class {exc}{_EXTENSION_HINT}") from None
        except Exception as exc:
            dangling = list(_dangling_paths(path)) if _is_dangling(exc) else []
            if len(dangling) > 1:  # every broken reference at once, as validate reports every other problem
                raise ValidationFailed([f"{path}: {w} points to an element that does not exist" for w in dangling]) \
                    from None
            raise ModelError(f"{path}: {_explain_load_error(path, exc)}") from None
        if not res.contents:
            raise ModelError(f"{path}: the model is empty")
        with paused_gc():
            self._check_references(path, res)
        return res.contents[0]

    def _read_fast(self, path, uri):
        """The resource read by :mod:`flyaq.xmiread`, or None for pyecore's reader (out of its scope, or a file
        this ModelSet has loaded already: pyecore returns that resource)."""
        if uri.normalize() in self.rset.resources:
            return None
        with open(path, "rb") as stream:
            tree = _safe_parse(stream)
        root = xmiread.read({pkg.nsURI: pkg for pkg in self.packages.values()}, tree)
        if root is None:
            return None
        res = self.rset.create_resource(uri)
        res.append(root)
        return res

    def _check_references(self, path, res):
        """Resolve every reference now so that a dangling one is reported with the element that holds it."""
        from .paths import element_path

        cross = {}  # EClass -> its non-containment references (eAllReferences walks every supertype each time)
        broken = []
        for root in res.contents:
            for obj in [root, *root.eAllContents()]:
                eclass = obj.eClass
                refs = cross.get(eclass)
                if refs is None:
                    refs = cross[eclass] = [r for r in eclass.eAllReferences() if not r.containment]
                for ref in refs:
                    values = obj.eGet(ref)
                    items = list(values) if ref.many else ([values] if values is not None else [])
                    for item in items:
                        try:
                            # touching a proxy resolves it; an unresolvable one raises
                            item.eClass
                        except Exception:
                            target = getattr(item, "_proxy_path", None)
                            where = f" ({target})" if target else ""
                            broken.append(f"{path}: {element_path(obj)}: reference '{ref.name}' points to an "
                                          f"element that does not exist or cannot be loaded{where}")
        if len(broken) == 1:
            raise ModelError(broken[0])
        if broken:  # every one at once
            raise ValidationFailed(broken)

    def new_resource(self, path):
        return self.rset.create_resource(URI(str(Path(path).resolve())))

    def place(self, root, path):
        """Make ``root`` the model of the file ``path`` without writing it (another process writes that file):
        references to its elements from a model saved later (a trace's) are then written as hrefs to ``path``, as
        when ``root`` has been saved there."""
        res = self.new_resource(path)
        res.append(root)
        return res

    def save(self, root, path, extra_roots=()):
        """Save ``root`` as XMI at ``path`` atomically (written to a temporary file, then renamed)."""
        path = Path(path)
        res = self.new_resource(path)
        res.append(root)
        for extra in extra_roots:
            res.append(extra)
        tmp = _temp_beside(path)
        try:
            # the fast writer forgets empty features (as below) of every element it visits
            # (a replaced XMIResource.save, e.g. a test's failing one, is always honoured)
            fast = FAST_XMI and type(res).save is _PYECORE_XMI_SAVE
            with paused_gc():
                data = _fast_xmi_bytes(res) if fast else None
            if data is not None:
                tmp.write_bytes(data)
            else:
                for r in res.contents:
                    for obj in [r, *r.eAllContents()]:
                        _forget_empty_features(obj)
                # defaults are written too: a required coordinate of exactly 0.0 must not vanish on save
                res.save(output=URI(str(tmp)), options={XMIOptions.SERIALIZE_DEFAULT_VALUES: True})
            os.replace(tmp, path)
        finally:
            if tmp.exists():
                tmp.unlink()
        return res


_UNKNOWN_TYPE = re.compile(r"Type (\S+) is unknown in .*?, (\S+) line (\d+)")
_NO_FEATURE = re.compile(r"Feature (\S+) does not exists for type (\S+) \((\S+) line (\d+)\)")
_BAD_TYPE = re.compile(r'Expected type <EClass name="([^"]+)">, but got type (\S+) .*for feature <\w+ (\w+):.* of '
                       r'<EClass name="([^"]+)">')
_ABSTRACT = re.compile(r"Can't instantiate abstract EClass (\S+)")
_BAD_VALUE = re.compile(r"(could not convert string to float|invalid literal for int\(\) with base 10): (.*)$")


def _check_names(path, pkg):
    """Every name of a metamodel is a well-formed identifier (EMF's EcoreValidator rule WellFormedName, for the
    names code and files are made from): a class or feature name becomes an XML tag or attribute name in every
    model saved, and a prefix a namespace declaration, so a name holding quotes or brackets would write broken or
    injected XML. Refused with the element named."""
    prefix = pkg.nsPrefix
    if not (isinstance(prefix, str) and prefix.isidentifier()):
        raise ModelError(f"{path}: package {pkg.name!r} has the namespace prefix {prefix!r}, not an identifier")
    for element in [pkg, *pkg.eAllContents()]:
        if isinstance(element, ENamedElement):
            name = element.name
            if not (isinstance(name, str) and name.isidentifier()):
                kind = element.eClass.name.removeprefix("E").lower()
                owner = getattr(element, "eContainer", lambda: None)()
                where = f" in {owner.name!r}" if isinstance(owner, ENamedElement) else ""
                raise ModelError(f"{path}: {kind} {name!r}{where} has a name that is not an identifier")


_EXTENSION_HINT = " (an extension's metamodel? load it with --extension DIR)"


def _is_dangling(exc) -> bool:
    """Whether pyecore's load failure ``exc`` is a reference to an element that does not exist."""
    msg = str(exc)
    return "broken proxy" in msg or "Index in path" in msg


def _explain_load_error(path, exc) -> str:
    """One line for a pyecore load failure, naming the line and element where pyecore's own message does not."""
    msg = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    if m := _UNKNOWN_TYPE.search(msg):
        return f"line {m.group(3)}: <{m.group(2)}> has an unknown class '{m.group(1)}'"
    if m := _NO_FEATURE.search(msg):
        return f"line {m.group(4)}: <{m.group(3)}> has an attribute '{m.group(1)}' that {m.group(2)} does not define"
    if m := _BAD_TYPE.search(msg):
        return f"'{m.group(3)}' of a {m.group(4)} must hold a {m.group(1)}, not a {m.group(2)}"
    if m := _ABSTRACT.search(msg):
        where = _find_attribute(path, lambda name, v: name.endswith("type") and v.split(":")[-1] == m.group(1))
        return f"{where + ': ' if where else ''}class '{m.group(1)}' is abstract and cannot be used in a model"
    if m := _BAD_VALUE.search(msg):
        value = m.group(2).strip().strip("'\"")
        kind = "number" if "float" in m.group(1) else "integer"
        where = _find_attribute(path, lambda name, v: v.strip() == value)
        return f"{where or 'an attribute'}: '{value[:40]}' is not a valid {kind}"
    if _is_dangling(exc):
        where = _find_dangling_path(path)
        return f"{where or 'a reference'} points to an element that does not exist"
    return f"cannot load model: {type(exc).__name__}: {msg}"


def _xml_tree(path):
    try:
        return etree.parse(str(path), SAFE_PARSER)
    except Exception:
        return None


def _find_attribute(path, predicate):
    tree = _xml_tree(path)
    if tree is None:
        return None
    for el in tree.iter(etree.Element):
        for name, value in el.attrib.items():
            if predicate(name, value):
                return f"line {el.sourceline}: <{etree.QName(el).localname}> {etree.QName(name).localname}"
    return None


def _navigate_xml(roots, fragment):
    """Follow a same-document pyecore/EMF path (``//@swarm/@models.0``) through the XML; None when it dangles."""
    parts = [p for p in fragment.lstrip("#").split("/") if p]
    index = 0
    if parts and parts[0].isdigit():
        index = int(parts.pop(0))
    if index >= len(roots):
        return None
    node = roots[index]
    for part in parts:
        if not part.startswith("@"):
            return node  # named or annotation segments: leave them to pyecore
        feat, _, pos = part[1:].partition(".")
        children = [c for c in node if isinstance(c.tag, str) and etree.QName(c).localname == feat]
        try:
            node = children[int(pos) if pos else 0]
        except (IndexError, ValueError):
            return None
    return node


def _find_dangling_path(path):
    return next(_dangling_paths(path), None)


def _dangling_paths(path):
    """Every same-document reference of the file at ``path`` that points at no element, as 'line N: <tag
    name='...'> reference feature="path"' (the element by its line, tag and name; the reference by its value)."""
    tree = _xml_tree(path)
    if tree is None:
        return
    root = tree.getroot()
    roots = [c for c in root if isinstance(c.tag, str)] if etree.QName(root).localname == "XMI" else [root]
    for el in tree.iter(etree.Element):
        for name, value in el.attrib.items():
            for token in value.split():
                if token.startswith(("//", "#//", "/")) and "@" in token and _navigate_xml(roots, token) is None:
                    named = f" name={el.get('name')!r}" if el.get("name") is not None else ""
                    yield (f"line {el.sourceline}: <{etree.QName(el).localname}{named}> reference "
                           f"{etree.QName(name).localname}=\"{token}\"")


# -- fast XMI writer ---------------------------------------------------------------------------------------------
# pyecore's XMIResource.save spends most of its time in per-element Python overhead (each reference path is found by
# a linear ``index`` in its parent list, every reference looks for an iD attribute among all the class's
# attributes). _fast_xmi_bytes writes, as text, the very document pyecore's lxml tree serialises to for a one-root
# resource -- same tags, attributes in the same order (features in ``_isset`` order), the same xsi:type and namespace
# prefixes, the same ``//@behaviours.0/@states.3`` paths, lxml's escapes and pretty print -- so the bytes are the same
# (tests/test_xmi_fast.py compares them). A reference to an element of another saved resource (a trace's, typed
# ecore:EObject) is written as pyecore writes it, ``<sources href="mission.xmi#//@swarm/@drones.0" xsi:type=...>``,
# by the generic loop. Anything else (several roots, a proxy, an element of no resource, iD attributes, map entries,
# unset values) returns None: pyecore saves it.

FAST_XMI = True
_PYECORE_XMI_SAVE = pyecore_xmi.XMIResource.save
_XSI_URL = pyecore_xmi.XSI_URL
_XMI_URL = pyecore_xmi.XMI_URL
_XSI_TYPE = etree.QName(_XSI_URL, "type").text
_ECORE_URI = "http://www.eclipse.org/emf/2002/Ecore"


class _NotFast(Exception):
    pass


_COMPACT_EVERY = 1 << 18  # pieces of the document kept apart before they are joined


def _feature_plan(feat):
    """How pyecore's _go_across treats ``feat``: (kind, name, many, extra)."""
    if feat.derived or feat.transient:
        return ("skip", None, False, None)
    name = feat._name
    etype = feat._eType
    if hasattr(etype, "eType") and etype.eType is dict:
        raise _NotFast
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
                                                                   None) == _ECORE_URI


# What lxml (libxml2) writes for a string: escapes in attribute values and in element text, and the characters XML
# cannot hold at all (lxml refuses them; the fast writer then leaves the file to pyecore, which refuses them too).
_ATTR_ESCAPES = str.maketrans({"&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "\t": "&#9;",
                               "\n": "&#10;", "\r": "&#13;"})
_TEXT_ESCAPES = str.maketrans({"&": "&amp;", "<": "&lt;", ">": "&gt;", "\r": "&#13;"})
_NEEDS_ESCAPE = re.compile(r'[&<>"\t\n\r]')
_NOT_XML = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\ud800-\udfff\ufffe\uffff]")


def _attr_text(text: str) -> str:
    if _NOT_XML.search(text):
        raise _NotFast
    return text.translate(_ATTR_ESCAPES) if _NEEDS_ESCAPE.search(text) else text


def _element_text(text: str) -> str:
    if _NOT_XML.search(text):
        raise _NotFast
    return text.translate(_TEXT_ESCAPES)


# -- specialised element writers -----------------------------------------------------------------------------------
#
# A model of a few hundred thousand elements has only a few dozen shapes (the features set on an element, in
# ``_isset`` order). The generic loop (``element_generic`` in _write_fast) pays, per feature of every element, a plan
# lookup, a dispatch on the plan's kind and the emission of each piece of text; a writer specialised for one shape
# runs the features in that order with their kinds decided once and, when every feature is written and every
# reference already resolved, emits the element's line in one piece. Writers are generated source compiled once
# per *signature* (the kinds of the features in order, e.g. ("num", "num", "cont")): the source holds nothing but
# fixed text and numbered local names; every metamodel value (feature names, features, types, the text pieces made
# of names) is bound per save as a constant of the writer's closure (``k0``, ``f0``, ``a0`` ...), so no name from a
# metamodel (an extension's is untrusted) is ever parsed. ``tests/test_xmi_writer.py`` checks that both paths write
# the same bytes.

_WRITERS: dict = {}  # signature -> the compiled builder of its writers
_MAX_WRITERS = 1024  # beyond this many signatures, elements of a new signature take the generic loop
_MAX_SHAPES = 4096  # beyond this many shapes in one save, elements of a new shape take the generic loop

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
_W_STEP = {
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
    steps = "".join(_W_STEP[kind].replace("_I_", str(i)) for i, kind in enumerate(signature))
    slow = "".join((_W_SLOW_VALUE if kind in _W_VALUE_STEPS else _W_SLOW_PIECE).replace("_I_", str(i))
                   for i, kind in enumerate(signature))
    fast = "".join(f'{{a{i}}}{{r{i}!s}}"' if kind in _W_VALUE_STEPS else f"{{r{i}}}"
                   for i, kind in enumerate(signature))
    epilogue = _W_EPILOGUE.format(slow=slow, fs=fast)
    if not with_children:
        epilogue = epilogue.replace("not children", "True")
    return (_W_PROLOGUE.format(unpack=unpack, children="        children = []\n" if with_children else "")
            + steps + epilogue)


def _writer_builder(signature: tuple):
    """The compiled builder for ``signature`` (made once and cached), or None when the cache is full."""
    builder = _WRITERS.get(signature)
    if builder is None:
        if len(_WRITERS) >= _MAX_WRITERS:
            return None
        namespace = {"_FreshValue": FreshValue, "_EValue": EValue, "_EEnumLiteral": EEnumLiteral,
                     "_attr_text": _attr_text, "_element_text": _element_text,
                     "_forget_empty_feature": _forget_empty_feature, "_COMPACT_EVERY": _COMPACT_EVERY}
        source = writer_source(signature)
        exec(compile(source, "<flyaq.resources writer>", "exec"), namespace)  # noqa: S102 - fixed text, see above
        builder = _WRITERS[signature] = namespace["build"]
    return builder


def _signature_and_constants(feat, plan) -> tuple:
    """(the kind of ``feat``'s step, its constants in _W_CONSTANTS order) for its plan from ``_feature_plan``.
    The constants are made for this save (``T``, the tags of contained elements by class, is filled as it goes)."""
    kind, name, many, extra = plan
    if kind == "skip":
        return "skip", (None, feat) + (None,) * (len(_W_CONSTANTS) - 2)
    bools = (None, None)
    if kind == "num":
        code = "num"
    elif kind == "attr" and not many and getattr(extra, "__func__", None) is EDataType.to_string:
        code = "attr_str"
        bools = (_attr_text(extra(True)), _attr_text(extra(False)))
    elif kind == "attr" and not many and (extra is EBoolean.to_string or extra is EBooleanObject.to_string):
        code = "attr_bool"
        bools = (_attr_text(extra(True)), _attr_text(extra(False)))
    else:
        code = kind + ("s" if many else "")
    return code, (name, feat, extra, f' {name}="', f"<{name}", f"/@{name}." if many else f"/@{name}",
                  f"</{name}>\n", {}, *bools)


def _fast_xmi_bytes(res):
    """The bytes pyecore would write for ``res`` (SERIALIZE_DEFAULT_VALUES, lxml's pretty print), or None when the
    resource is out of this writer's scope (several roots, UUIDs, proxies, ID attributes...)."""
    try:
        return _write_fast(res)
    except _NotFast:
        return None


def _write_fast(res):
    if len(res.contents) != 1 or res.use_uuid:
        raise _NotFast
    root = res.contents[0]
    plans = {}
    prefixes, reverse = {}, {}

    def register(prefix, uri):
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

    type_names = {}

    def xsi_type(eclass):
        key = id(eclass)
        name = type_names.get(key)
        if name is None:
            pkg = eclass.ePackage
            register(pkg.nsPrefix, pkg.nsURI)
            name = type_names[key] = f"{reverse[pkg.nsURI]}:{eclass.name}"
        prefixes["xsi"] = _XSI_URL
        return name

    def href_type(eclass):
        # the xsi:type of an href, registered as pyecore's _add_explicit_type does (xsi first, then the package)
        prefixes["xsi"] = _XSI_URL
        return xsi_type(eclass)

    tops = {id(root): None}  # id(element) -> the root above it, None for this resource's root
    alive = [root]  # keeps the elements of ``tops`` alive while their ids are keys
    external = _ExternalFragments()
    relative = {}  # id(resource) -> its URI relative to this resource's

    def top_of(obj):
        """The root above ``obj`` (None: this resource's root), memoised."""
        chain = []
        cur = obj
        while id(cur) not in tops:
            if type(cur) is EProxy:
                raise _NotFast  # an unresolved proxy: pyecore writes its path
            chain.append(cur)
            up = cur._container
            if up is None or not hasattr(up, "eClass"):
                tops[id(cur)] = cur  # another root
                break
            cur = up
        top = tops[id(cur)]
        for element in chain:
            tops[id(element)] = top
        alive.extend(chain)
        return top

    def split_by_resource(values):
        inside, outside = [], []
        for v in values:
            (inside if id(v) in fragments or top_of(v) is None else outside).append(v)
        return inside, outside

    def href_of(target):
        """``other.xmi#//@a.0/@b`` for an element of another resource, as pyecore's _build_path_from writes it."""
        other = top_of(target)._eresource
        if other is None or other is res or other.use_uuid or has_id_attribute(target.eClass):
            raise _NotFast  # no file to name, or named by an id: pyecore's business
        uri = relative.get(id(other))
        if uri is None:
            uri = relative[id(other)] = res.uri.relative_from_me(other.uri)
            alive.append(other)
        return f"{uri}#{external.get(target, other)}"

    root_pkg = root.eClass.ePackage
    register(root_pkg.nsPrefix, root_pkg.nsURI)
    fragments = {id(root): "/"}  # id(object) -> URI fragment, for every serialised object
    # the document as a list of strings and, for references, (target or targets, many) to resolve at the end
    out = []
    emit = out.append

    def compact():
        # a large model is millions of small pieces: joined into one string per run between unresolved references
        # as the document grows, they hold a fifth of the memory (out[0] is the root's tag, filled in at the end)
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
    id_attrs = {}
    escapes = {}  # attribute text -> its escaped form

    def has_id_attribute(eclass):
        has_id = id_attrs.get(eclass)
        if has_id is None:
            has_id = id_attrs[eclass] = pyecore_resource.Resource.get_id_attribute(eclass) is not None
        return has_id

    def attr_many(name, to_string, value, children):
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
                    raise _NotFast
                children.append(("text", name, text, None, None))
            return ""
        return f' {name}="{_attr_text(" ".join(strings))}"'

    def element_generic(obj, frag, indent, open_tag):
        """Append ``obj``'s element: ``open_tag`` is ``'<name'`` (with its xsi:type) at ``indent`` (None: the
        root, whose tag and namespace declarations are known only at the end). True if it closed itself.
        The reference the specialised writers (see writer_for) reproduce, and the path of a shape none is made
        for."""
        children = []  # ("obj", child, frag, tag, name), ("text", name, text, None, None), ("href", name, href, type, None)
        if len(out) > _COMPACT_EVERY:
            compact()
        if indent is not None:
            emit(indent)  # (a writer writes its own indentation)
        emit(open_tag)
        isset = obj._isset
        od = obj.__dict__
        for feat in list(isset):
            plan = plans.get(feat)
            if plan is None:
                plan = plans[feat] = _feature_plan(feat)
            kind, name, many, extra = plan
            if kind == "skip":
                _forget_empty_feature(obj, feat)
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
                    emit(f' {name}="{_attr_text(text) if text.__class__ is str else text}"')
                    continue
            # _forget_empty_features: an emptied list or None is unset, not written
            if value is None or (many and not len(value)):
                del isset[feat]
                continue
            if kind == "attr":
                if many:
                    text = attr_many(name, extra, value, children)
                    if text:
                        emit(text)
                    continue
                text = extra(value)
                if text.__class__ is str:
                    # state names, task names and literals repeat across thousands of elements: escaped once each
                    escaped = escapes.get(text)
                    if escaped is None:
                        escaped = _attr_text(text)
                        if len(escapes) < 65536:
                            escapes[text] = escaped
                    emit(f' {name}="{escaped}"')
                else:
                    emit(f' {name}="{text}"')
            elif kind == "ref":
                # a target already written (a transition's states, a hover's messages) is resolved at once,
                # the others once the whole document is known
                target_frag = None if many else fragments.get(id(value))
                if target_frag is not None and not has_id_attribute(value.eClass):
                    emit(f' {name}="{target_frag}"')
                    continue
                inside, outside = split_by_resource(value if many else (value,))
                if inside:
                    emit(f' {name}="')
                    emit((inside, True) if many else (value, False))
                    emit('"')
                # as pyecore: each element of another resource is a child element <name href=... xsi:type=.../>
                # in feature order (the trace's sources and targets)
                for target in outside:
                    children.append(("href", name, href_of(target), href_type(target.eClass), None))
            else:
                items = value if many else (value,)
                for i, child in enumerate(items):
                    ceclass = child.eClass
                    same = extra is ceclass or extra == ceclass
                    tag = f"<{name}" if same else f'<{name} xsi:type="{xsi_type(ceclass)}"'
                    cfrag = f"{frag}/@{name}.{i}" if many else f"{frag}/@{name}"
                    fragments[id(child)] = cfrag
                    children.append(("obj", child, cfrag, tag, name))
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
                if not element(c[1], c[2], inner, c[3]):
                    emit(f"{inner}</{c[4]}>\n")
            elif c[0] == "href":
                emit(f'{inner}<{c[1]} href="{_attr_text(c[2])}" xsi:type="{c[3]}"/>\n')
            else:
                emit(f"{inner}<{c[1]}>{_element_text(c[2])}</{c[1]}>\n")
        return False

    writers = {}  # tuple of an element's set features (its shape) -> this save's writer for that shape

    def writer_for(shape):
        """The writer of elements whose set features are ``shape`` (in ``_isset`` order): ``write(obj, frag,
        indent, open_tag)`` does what ``element_generic`` does for such an element, in straight-line code."""
        if len(writers) >= _MAX_SHAPES:
            return element_generic
        signature, constants = [], []
        for feat in shape:
            plan = plans.get(feat)
            if plan is None:
                plan = plans[feat] = _feature_plan(feat)
            if plan[0] == "ref" and plan[3] == "any":
                # a reference to any element (a trace's): its targets are in other resources, whose hrefs only
                # the generic loop writes (the specialised ones resolve inside the resource or leave it to pyecore)
                writers[shape] = element_generic
                return element_generic
            code, values = _signature_and_constants(feat, plan)
            signature.append(code)
            constants.append(values)
        builder = _writer_builder(tuple(signature))
        if builder is None:
            write = element_generic
        else:
            write = builder((emit, out, compact, fragments, escapes, xsi_type, id_attrs, has_id_attribute, attr_many,
                             writers, writer_for), tuple(constants))
        writers[shape] = write
        return write

    def element(obj, frag, indent, open_tag):
        shape = tuple(obj._isset)
        write = writers.get(shape)
        if write is None:
            write = writer_for(shape)
        return write(obj, frag, indent, open_tag)

    uri_tag = root_pkg.nsURI
    root_name = f"{root_pkg.nsPrefix}:{root.eClass.name}" if uri_tag else root.eClass.name
    root_closed = element(root, "/", None, None)

    def path_of(target):
        f = fragments.get(id(target))
        if f is None:
            raise _NotFast  # outside this resource, a proxy, a class: pyecore's business
        if has_id_attribute(target.eClass):
            raise _NotFast
        return f

    nsmap = {"xmi": _XMI_URL}
    nsmap.update(prefixes)
    decls = "".join(f' xmlns:{k}="{_attr_text(v)}"' for k, v in nsmap.items())
    out[0] = f"<?xml version='1.0' encoding='UTF-8'?>\n<{root_name}{decls}"
    if not root_closed:
        out.append(f"</{root_name}>\n")
    parts = []
    for piece in out:
        if piece.__class__ is tuple:
            value, many = piece
            parts.append(" ".join(path_of(x) for x in value) if many else path_of(value))
        else:
            parts.append(piece)
    return "".join(parts).encode("utf-8")


class _ExternalFragments:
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


def _forget_empty_features(obj):
    """pyecore writes every feature ever set: an emptied list as the text 'EOrderedSet()' and None as xsi:nil.
    Unset them, so the file says what the model holds."""
    for feat in list(obj._isset):
        _forget_empty_feature(obj, feat)


def _forget_empty_feature(obj, feat):
    try:
        value = obj.eGet(feat)
    except Exception:
        return
    if value is None or (feat.many and len(value) == 0):
        obj._isset.pop(feat, None)


def _temp_beside(path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        # mkstemp makes the file private (0600); the file renamed into place gets the mode any new file of this
        # user gets (0666 less the umask), so a ground station or a team mate can read the plan as before
        if hasattr(os, "fchmod"):
            os.fchmod(fd, 0o666 & ~_umask())
    finally:
        os.close(fd)
    return Path(name)


def _umask() -> int:
    # the process's umask can only be read by setting it: set it back at once
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def atomic_write(path, data: bytes):
    """Write bytes to ``path`` through a temporary file in the same folder renamed into place."""
    path = Path(path)
    tmp = _temp_beside(path)
    try:
        tmp.write_bytes(data)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def atomic_write_text(path, text: str):
    atomic_write(path, text.encode("utf-8"))


def digest(*parts) -> str:
    """A short stable digest of plain data, used to key Divide/Appr/Cover records by their context."""
    h = hashlib.sha256()
    for p in parts:
        h.update(repr(p).encode())
    return h.hexdigest()[:16]
