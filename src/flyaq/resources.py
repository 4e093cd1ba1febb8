"""Metamodels and XMI input/output.

Every metamodel, core or extension, is loaded dynamically from its ``.ecore`` file; no generated static classes are
used (see the README's architecture section for why). All XML goes through one hardened lxml parser: no DTD is
loaded, no entity is resolved or expanded, no network is touched.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from importlib import resources as importlib_resources
from pathlib import Path

from lxml import etree
from pyecore.ecore import EPackage
from pyecore.resources import ResourceSet, URI
from pyecore.resources import xmi as pyecore_xmi

from .errors import ModelError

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


def _safe_parse(source, parser=None):
    """Replacement for the ``parse`` pyecore's XMI reader calls: parse with SAFE_PARSER and refuse any DTD."""
    tree = etree.parse(source, SAFE_PARSER)
    if tree.docinfo.internalDTD is not None or tree.docinfo.doctype:
        raise ModelError("a DOCTYPE is not allowed in a model file (entities are never expanded)")
    return tree


# pyecore's XMIResource.load calls the module-level name ``parse``; pointing it at the hardened parser makes every
# XMI and .ecore file loaded in this process safe, including the ones pyecore loads itself for cross references.
pyecore_xmi.parse = _safe_parse


def metamodel_path(name: str) -> Path:
    """Path of a bundled metamodel: ``mml`` -> ``.../metamodels/mml.ecore``; ``extensions/monitoring`` too."""
    base = importlib_resources.files("flyaq.metamodels")
    return Path(str(base.joinpath(f"{name}.ecore")))


def _describe_xml_error(path, exc) -> str:
    msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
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
        cls = self.packages[package].getEClassifier(class_name)
        if cls is None:
            raise KeyError(f"{package}!{class_name}")
        return cls

    def create(self, package: str, class_name: str, /, **features):
        """Instantiate ``package!class_name`` and set the given features; lists are extended."""
        obj = self.eclass(package, class_name)()
        for key, value in features.items():
            if isinstance(value, (list, tuple)):
                getattr(obj, key).extend(value)
            else:
                setattr(obj, key, value)
        return obj

    # -- models -------------------------------------------------------------------------------------------
    def load(self, path):
        """Load an XMI model and return its first root. Every failure is a one-line ModelError."""
        path = Path(path)
        if not path.is_file():
            raise ModelError(f"{path}: no such file")
        uri = URI(str(path.resolve()))
        try:
            res = self.rset.get_resource(uri)
        except ModelError as exc:
            raise ModelError(f"{path}: {exc}") from None
        except etree.XMLSyntaxError as exc:
            raise ModelError(_describe_xml_error(path, exc)) from None
        except KeyError as exc:
            raise ModelError(f"{path}: unknown metamodel or class {exc}") from None
        except Exception as exc:
            raise ModelError(f"{path}: cannot load model: {type(exc).__name__}: {exc}") from None
        if not res.contents:
            raise ModelError(f"{path}: the model is empty")
        self._check_references(path, res)
        return res.contents[0]

    def _check_references(self, path, res):
        """Resolve every reference now so that a dangling one is reported with the element that holds it."""
        from .paths import element_path

        for root in res.contents:
            for obj in [root, *root.eAllContents()]:
                for ref in obj.eClass.eAllReferences():
                    if ref.containment:
                        continue
                    values = obj.eGet(ref)
                    items = list(values) if ref.many else ([values] if values is not None else [])
                    for item in items:
                        try:
                            # touching a proxy resolves it; an unresolvable one raises
                            item.eClass
                        except Exception:
                            raise ModelError(
                                f"{path}: {element_path(obj)}: reference '{ref.name}' points to an element that "
                                f"does not exist"
                            ) from None

    def new_resource(self, path):
        return self.rset.create_resource(URI(str(Path(path).resolve())))

    def save(self, root, path, extra_roots=()):
        """Save ``root`` as XMI at ``path`` atomically (written to a temporary file, then renamed)."""
        path = Path(path)
        res = self.new_resource(path)
        res.append(root)
        for extra in extra_roots:
            res.append(extra)
        tmp = _temp_beside(path)
        try:
            res.save(output=URI(str(tmp)))
            os.replace(tmp, path)
        finally:
            if tmp.exists():
                tmp.unlink()
        return res


def _temp_beside(path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    return Path(name)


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
