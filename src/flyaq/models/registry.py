"""The metamodel registry and the set of models of one run (:class:`ModelSet`).

Every metamodel, core or extension, is loaded dynamically from its ``.ecore`` file; no generated static classes are
used (see the README's architecture section for why). Models are loaded through the hardened parser
(:mod:`flyaq.models.xmlsafe`), by the fast reader where it covers the file, and saved atomically, by the fast
writer where it covers the model; load failures become one-line errors (:mod:`flyaq.models.loaderrors`).
"""

from __future__ import annotations

import os
from importlib import resources as importlib_resources
from pathlib import Path

from lxml import etree
from pyecore.ecore import ENamedElement, EPackage
from pyecore.resources import ResourceSet, URI
from pyecore.resources import xmi as pyecore_xmi
from pyecore.resources.xmi import XMIOptions

from ..errors import ModelError, ValidationFailed
from . import reader, writer
from .atomic import atomic_write, temp_beside
from .elements import extend_fresh, forget_empty_features, plan_for
from .gcpause import paused_gc
from .loaderrors import EXTENSION_HINT, dangling_paths, describe_xml_error, explain_load_error, is_dangling
from .makers import create_fresh
from .xmlsafe import safe_parse

__all__ = ["CORE_METAMODELS", "metamodel_path", "ModelSet"]

CORE_METAMODELS = ("mml", "qbl", "divide", "appr", "cover", "trace")
_PYECORE_XMI_SAVE = pyecore_xmi.XMIResource.save


def metamodel_path(name: str) -> Path:
    """Path of a bundled metamodel: ``mml`` -> ``.../metamodels/mml.ecore``; ``extensions/monitoring`` too."""
    base = importlib_resources.files("flyaq.metamodels")
    return Path(str(base.joinpath(f"{name}.ecore")))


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
            raise ModelError(describe_xml_error(path, exc)) from None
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

        The element is new, so most assignments take :mod:`flyaq.models.makers`' direct path; the rest (and every value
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
                fast = self._read_fast(path, uri)
                res = fast or self.rset.get_resource(uri)
        except ModelError as exc:
            raise ModelError(f"{path}: {exc}") from None
        except etree.XMLSyntaxError as exc:
            raise ModelError(describe_xml_error(path, exc)) from None
        except KeyError as exc:
            raise ModelError(f"{path}: unknown metamodel or class {exc}{EXTENSION_HINT}") from None
        except Exception as exc:
            dangling = list(dangling_paths(path)) if is_dangling(exc) else []
            if len(dangling) > 1:  # every broken reference at once, as validate reports every other problem
                raise ValidationFailed([f"{path}: {w} points to an element that does not exist" for w in dangling]) \
                    from None
            raise ModelError(f"{path}: {explain_load_error(path, exc)}") from None
        if not res.contents:
            raise ModelError(f"{path}: the model is empty")
        if res is not fast:  # the fast reader resolved every reference to an element of the file (or declined)
            with paused_gc():
                self._check_references(path, res)
        return res.contents[0]

    def _read_fast(self, path, uri):
        """The resource read by :mod:`flyaq.models.reader`, or None for pyecore's reader (out of its scope, or a file
        this ModelSet has loaded already: pyecore returns that resource)."""
        if not reader.FAST or uri.normalize() in self.rset.resources:
            return None  # (with the fast paths off, the file is not parsed twice)
        with open(path, "rb") as stream:
            tree = safe_parse(stream)
        root = reader.read({pkg.nsURI: pkg for pkg in self.packages.values()}, tree)
        if root is None:
            return None
        res = self.rset.create_resource(uri)
        res.append(root)
        return res

    def _check_references(self, path, res):
        """Resolve every reference now so that a dangling one is reported with the element that holds it."""
        from ..paths import element_path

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
        # the fast writer forgets empty features (as below) of every element it visits
        # (a replaced XMIResource.save, e.g. a test's failing one, is always honoured)
        data = None
        if writer.FAST_XMI and type(res).save is _PYECORE_XMI_SAVE:
            with paused_gc():
                data = writer.fast_xmi_bytes(res)
        if data is not None:
            atomic_write(path, data)
            return res
        for r in res.contents:
            for obj in [r, *r.eAllContents()]:
                forget_empty_features(obj)
        tmp = temp_beside(path)
        try:
            # defaults are written too: a required coordinate of exactly 0.0 must not vanish on save
            res.save(output=URI(str(tmp)), options={XMIOptions.SERIALIZE_DEFAULT_VALUES: True})
            os.replace(tmp, path)
        finally:
            if tmp.exists():
                tmp.unlink()
        return res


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
