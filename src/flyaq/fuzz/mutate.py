"""Mutation operators over the XMI tree of a mission: each takes ``(tree, rng)``, changes the tree in place and
returns a :class:`Change` saying what it did.

The operators are grouped by mutation class (the rows of the fuzzer's table): ``delete``, ``duplicate``,
``retype``, ``extreme-number``, ``broken-reference``, ``hostile-string``, ``deep-nesting``, ``huge-list``,
``doctype`` and ``garbage``. They know XMI and the shape of MML files (``xsi:type``, ``//@feature.index``
references, coordinates), nothing of flyaq's code: a mutated mission is what a careless user or an attacker could
send. Operators that work below the XML tree (a DOCTYPE, bytes XML 1.0 forbids, truncation) return a ``raw``
function applied to the serialised bytes.

>>> import random
>>> tree = etree.ElementTree(etree.fromstring(b'<a><b name="x"/><b name="y"/></a>'))
>>> delete_element(tree, random.Random(1)).kind
'delete'
"""

from __future__ import annotations

import copy
import math
import random
import re
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Callable

from lxml import etree

from .hostile import CANARY, HOSTILE_STRINGS, RAW_HOSTILE

__all__ = ["Change", "CLASSES", "OPERATORS", "EXTREME_NUMBERS", "MAX_BYTES", "mutate", "serialise",
           "delete_element", "duplicate_element", "retype_element", "extreme_number", "break_reference",
           "hostile_string", "deep_nesting", "huge_list", "doctype", "garbage", "metamodel_classes"]

XSI_TYPE = "{http://www.w3.org/2001/XMLSchema-instance}type"
XMI_ID = "{http://www.omg.org/XMI}id"
# the input cap of flyaq's model reader is 64 MiB: stay inside it so that the cost of a large valid file is tested
MAX_BYTES = 60 * 1024 * 1024
# far-away no-fly zones: a grid of this many columns, this many degrees apart (2,000 zones: 20 km x 22 km)
FAR_ZONE_COLUMNS, FAR_ZONE_STEP = 45, 0.005

EXTREME_NUMBERS = ("0", "-1", "-0.0", "1e308", "-1e308", "1e400", "nan", "NaN", "inf", "-inf", "INF", "1e-300",
                   "-1e-300", "4.9e-324", "99999999999999999999999999999999", "-9223372036854775809", "1e15",
                   "0x10", "1_000", " 5 ", "", "abc", "5e", "١٢٣")


@dataclass(frozen=True)
class Change:
    """What an operator did: its class, a one-line description, the hostile strings it planted and an optional
    function over the serialised bytes."""

    kind: str
    description: str
    planted: tuple = ()
    raw: Callable[[bytes], bytes] | None = field(default=None, compare=False)


def serialise(tree, change: Change | None = None) -> bytes:
    """The bytes of a mutated tree, as flyaq writes XMI (UTF-8, declaration), after the change's raw step."""
    data = etree.tostring(tree, xml_declaration=True, encoding="UTF-8")
    return change.raw(data) if change is not None and change.raw is not None else data


def _elements(tree, root_too=False):
    root = tree.getroot()
    return [e for e in root.iter() if isinstance(e.tag, str) and (root_too or e is not root)]


def _local(tag) -> str:
    return etree.QName(tag).localname


def _label(e) -> str:
    """``drones 'd2'`` or ``zone (mml:Polygon)``: enough to find the element in the file."""
    bits = [_local(e.tag)]
    if e.get(XSI_TYPE):
        bits.append(f"({e.get(XSI_TYPE)})")
    if e.get("name") is not None:
        bits.append(repr(e.get("name")[:40]))
    parent = e.getparent()
    if parent is not None and parent.getparent() is not None:
        bits.append(f"in {_local(parent.tag)}")
    return " ".join(bits)


def _is_number(text) -> bool:
    try:
        float(text)
    except (TypeError, ValueError):
        return False
    return True


def _is_reference(text) -> bool:
    tokens = text.split()
    return bool(tokens) and all(t.startswith(("//", "#")) or "#//" in t for t in tokens)


def _attributes(tree, predicate):
    """(element, attribute name) for every attribute whose value satisfies ``predicate`` (xsi:type and xmi:*
    left out)."""
    out = []
    for e in _elements(tree, root_too=True):
        for name, value in e.attrib.items():
            if name == XSI_TYPE or name.startswith("{http://www.omg.org/XMI}"):
                continue
            if predicate(name, value):
                out.append((e, name))
    return out


# -- delete, duplicate --------------------------------------------------------------------------------------------

def delete_element(tree, rng) -> Change:
    """Remove one element (with its contents) or one attribute."""
    elements = _elements(tree)
    if rng.random() < 0.25:
        e, name = rng.choice(_attributes(tree, lambda n, v: True))
        del e.attrib[name]
        return Change("delete", f"delete attribute {_local(name)} of {_label(e)}")
    e = rng.choice(elements)
    e.getparent().remove(e)
    return Change("delete", f"delete {_label(e)}")


def duplicate_element(tree, rng) -> Change:
    """Insert a copy of an element beside it: plain, with both marked by one xmi:id, or with a renamed copy."""
    e = rng.choice(_elements(tree))
    twin = copy.deepcopy(e)
    how = rng.choice(("plain", "same xmi:id", "unique xmi:id", "renamed"))
    if how == "same xmi:id":
        e.set(XMI_ID, "fz1")
        twin.set(XMI_ID, "fz1")
    elif how == "unique xmi:id":
        e.set(XMI_ID, "fz1")
        twin.set(XMI_ID, "fz2")
    elif how == "renamed" and twin.get("name") is not None:
        twin.set("name", twin.get("name") + " copy")
    e.addnext(twin)
    return Change("duplicate", f"duplicate {_label(e)} ({how})")


# -- retype --------------------------------------------------------------------------------------------------------

@lru_cache(maxsize=1)
def metamodel_classes() -> tuple:
    """(qualified name ``prefix:Class``, abstract, supertype names) of every class of the bundled metamodels and
    the solar extension, read from the .ecore files as data."""
    from ..models.registry import metamodel_path

    files = [metamodel_path("mml"), metamodel_path("extensions/monitoring")]
    solar = Path(__file__).resolve().parents[3] / "examples" / "extensions" / "solar" / "solar.ecore"
    try:
        import flyaq.examples as bundled

        solar = Path(bundled.__file__).parent / "extensions" / "solar" / "solar.ecore"
    except ImportError:  # the examples are not installed: the classes of the core suffice
        pass
    if solar.is_file():
        files.append(solar)
    out = []
    parser = etree.XMLParser(resolve_entities=False, no_network=True)
    for path in files:
        root = etree.parse(str(path), parser).getroot()
        prefix = root.get("nsPrefix")
        for c in root.iter("eClassifiers"):
            if c.get(XSI_TYPE) != "ecore:EClass":
                continue
            supers = tuple(s.rsplit("//", 1)[-1] for s in (c.get("eSuperTypes") or "").split())
            out.append((f"{prefix}:{c.get('name')}", c.get("abstract") == "true", supers))
    return tuple(out)


def retype_element(tree, rng) -> Change:
    """Change an element's class: to a sibling class (same supertype), another concrete class, an abstract one,
    a class that does not exist, an undeclared prefix, or rename its tag to a feature that does not exist."""
    elements = _elements(tree)
    typed = [e for e in elements if e.get(XSI_TYPE)]
    e = rng.choice(typed if typed and rng.random() < 0.7 else elements)
    classes = metamodel_classes()
    old = e.get(XSI_TYPE)
    old_name = old.split(":")[-1] if old else None
    supers = next((s for q, _, s in classes if q.split(":")[-1] == old_name), ())
    siblings = [q for q, abstract, s in classes if not abstract and set(s) & set(supers) and q != old]
    how = rng.choice(("sibling", "sibling", "other concrete", "abstract", "nonsense", "undeclared prefix",
                      "no prefix", "empty", "tag"))
    if how == "sibling" and not siblings:
        how = "other concrete"
    label = _label(e)
    if how == "tag":
        new_tag = _local(e.tag) + "Z"
        e.tag = new_tag
        return Change("retype", f"rename the tag of {label} to {new_tag}")
    new = {"sibling": lambda: rng.choice(siblings) if siblings else "mml:BasicTask",
           "other concrete": lambda: rng.choice([q for q, a, _ in classes if not a]),
           "abstract": lambda: rng.choice([q for q, a, _ in classes if a]),
           "nonsense": lambda: "mml:NoSuchClass",
           "undeclared prefix": lambda: "zz:Task",
           "no prefix": lambda: old_name or "Task",
           "empty": lambda: ""}[how]()
    e.set(XSI_TYPE, new)
    return Change("retype", f"xsi:type of {label}: {old!r} -> {new!r} ({how})")


# -- numbers -------------------------------------------------------------------------------------------------------

def extreme_number(tree, rng) -> Change:
    """Set a numeric attribute (or all of one element's) to an extreme or malformed number."""
    slots = _attributes(tree, lambda n, v: _is_number(v))
    e, name = rng.choice(slots)
    value = rng.choice(EXTREME_NUMBERS)
    if rng.random() < 0.2:
        names = [n for n, v in e.attrib.items() if _is_number(v)]
        for n in names:
            e.set(n, value)
        return Change("extreme-number", f"{', '.join(_local(n) for n in names)} of {_label(e)} = {value!r}")
    old = e.get(name)
    e.set(name, value)
    return Change("extreme-number", f"{_local(name)} of {_label(e)}: {old} -> {value!r}")


# -- references ----------------------------------------------------------------------------------------------------

def break_reference(tree, rng) -> Change:
    """Point a reference at a missing element, at an element of the wrong type, at nothing, at another file."""
    slots = _attributes(tree, lambda n, v: _is_reference(v))
    e, name = rng.choice(slots)
    old = e.get(name)
    tokens = old.split()
    # the paths held by the other reference attributes: real elements, most of another type than this one wants
    others = sorted({t for el, n in slots if n != name for t in el.get(n).split()})
    how = rng.choice(("missing index", "missing feature", "wrong type", "wrong type", "empty", "garbage",
                      "other file", "network", "self", "one of many"))
    if how == "wrong type":
        fixed = ["//@context/@noFlyZones.0", "//@swarm/@models.0", "//@safety", "//", "//@graph", "//@swarm"]
        new = rng.choice(others + fixed if others else fixed)
    elif how == "missing index":
        head = tokens[0].rsplit(".", 1)[0] if "." in tokens[0] else tokens[0]
        new = f"{head}.{rng.choice((99, -1, 2 ** 70))}"
    else:
        new = {"missing feature": "//@nothing.0", "empty": "", "garbage": rng.choice(("//@@@", "#", "//@.", "x")),
               "other file": "other.xmi#//@swarm/@drones.0", "network": "http://127.0.0.1:9/m.xmi#//@swarm",
               "self": "//@graph/@tasks.0 " * 3,
               "one of many": " ".join(tokens + ["//@swarm/@drones.77"])}[how].strip()
    e.set(name, new)
    return Change("broken-reference", f"{_local(name)} of {_label(e)}: {old!r} -> {new[:60]!r} ({how})")


# -- hostile strings -----------------------------------------------------------------------------------------------

def _string_slots(tree):
    return _attributes(tree, lambda n, v: not _is_number(v) and not _is_reference(v))


def hostile_string(tree, rng) -> Change:
    """Put a hostile string into one string attribute, or into every name (made distinct by a suffix), or bytes
    XML 1.0 forbids into a name."""
    slots = _string_slots(tree)
    if rng.random() < 0.12:
        e, name = rng.choice(slots)
        bad = rng.choice(RAW_HOSTILE)
        label = _label(e)
        e.set(name, "@RAWFZ@")
        return Change("hostile-string", f"raw bytes {bad!r} in {_local(name)} of {label}",
                      raw=lambda data: data.replace(b"@RAWFZ@", bad))
    s = rng.choice(HOSTILE_STRINGS)
    names = [(e, n) for e, n in slots if n == "name"]
    if rng.random() < 0.35 and names and len(s) * len(names) < MAX_BYTES // 2:
        for i, (e, n) in enumerate(names):
            e.set(n, f"{s}{i}" if s else f"{i}")
        return Change("hostile-string", f"every name = {s[:60]!r} + index", planted=(s,))
    e, name = rng.choice(slots)
    label = _label(e)
    e.set(name, s)
    return Change("hostile-string", f"{_local(name)} of {label} = {s[:60]!r}", planted=(s,))


# -- size and depth ------------------------------------------------------------------------------------------------

def deep_nesting(tree, rng) -> Change:
    """Nest elements very deep inside one element: unknown tags, or the element's own tag again."""
    e = rng.choice(_elements(tree))
    depth = rng.choice((64, 300, 3000, 100_000))
    tag = rng.choice(("fz", e.tag))
    # spliced as text: lxml takes minutes to build and serialise 100,000 nested elements (the parent making the
    # variant stops reading the running ones meanwhile: 154 s for one, which the variants beside it were charged)
    ns, local = (tag[1:].split("}", 1) if tag.startswith("{") else (None, tag))
    prefix = next((p for p, uri in (e.nsmap or {}).items() if uri == ns and p), None) if ns else None
    name = f"{prefix}:{local}" if prefix else local
    e.append(etree.Element("fzdeep"))
    return Change("deep-nesting", f"{depth} nested <{_local(tag)}> inside {_label(e)}",
                  raw=_splice("fzdeep", f"<{name}>" * depth + f"</{name}>" * depth))


def _coordinate_lists(tree):
    """Elements holding a list of coordinates (polygon vertices, line coordinates)."""
    out = []
    for e in _elements(tree):
        kids = [k for k in e if isinstance(k.tag, str) and k.get("longitude") is not None]
        if len(kids) >= 2:
            out.append((e, kids))
    return out


def _splice(placeholder, text: str):
    """A raw step putting ``text`` where the empty element ``placeholder`` was serialised: hundreds of thousands
    of elements are written as text in a fraction of the time lxml takes to copy them."""
    mark = f"<{placeholder}/>".encode()
    return lambda data: data.replace(mark, text.encode(), 1)


def huge_list(tree, rng) -> Change:
    """Grow a coordinate list (densified ring, jittered points) or the number of no-fly zones, within the input
    cap."""
    n = rng.choice((2_000, 20_000, 100_000, 400_000))
    how = rng.choice(("densify", "jitter", "far zones"))
    zones = [z for z in _elements(tree) if _local(z.tag) == "noFlyZones"]
    if how == "far zones" and zones:
        zone = zones[0]
        text = etree.tostring(zone, encoding="unicode").strip()
        n = min(n, MAX_BYTES // (len(text) + 8))
        # a grid of copies FAR_ZONE_STEP apart, starting 5.5 km north of the zone: zones the routes never come
        # near, inside the 50 km a mission may span (flyaq.limits), so that their cost is tested, not a refusal
        degree = re.compile(r'(longitude|latitude)="([^"]+)"')
        copies = []
        for i in range(n):
            row, col = divmod(i, FAR_ZONE_COLUMNS)
            shift = {"latitude": 0.05 + row * FAR_ZONE_STEP, "longitude": (col - FAR_ZONE_COLUMNS // 2) * FAR_ZONE_STEP}
            shifted = degree.sub(lambda m: f'{m.group(1)}="{float(m.group(2)) + shift[m.group(1)]!r}"', text)
            copies.append(re.sub(r'name="[^"]*"', f'name="far{i}"', shifted, count=1))
        zone.addnext(etree.Element("fzhuge"))
        return Change("huge-list", f"{n} far-away no-fly zones", raw=_splice("fzhuge", "\n".join(copies)))
    if how == "far zones":
        how = "densify"
    e, kids = rng.choice(_coordinate_lists(tree))
    tag = _local(kids[0].tag)
    alt = kids[0].get("altitude", "0.0")
    n = min(n, MAX_BYTES // 90)
    pts = [(float(k.get("longitude")), float(k.get("latitude"))) for k in kids]
    for k in kids:
        e.remove(k)
    out = []
    for i in range(n):
        if how == "densify":
            t = i * len(pts) / n
            a, b = pts[int(t)], pts[(int(t) + 1) % len(pts)]
            f = t - math.floor(t)
            lon, lat = a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])
        else:
            lon, lat = pts[0][0] + rng.uniform(-1e-3, 1e-3), pts[0][1] + rng.uniform(-1e-3, 1e-3)
        out.append(f'<{tag} longitude="{lon!r}" latitude="{lat!r}" altitude="{alt}"/>')
    e.append(etree.Element("fzhuge"))
    return Change("huge-list", f"{n} coordinates ({how}) in {_label(e)}", raw=_splice("fzhuge", "\n".join(out)))


# -- below the tree: DOCTYPE, garbage ------------------------------------------------------------------------------

_BOMB = ('<!DOCTYPE mml:Mission [<!ENTITY a "FZENTITYFZENTITY">' +
         "".join(f'<!ENTITY {chr(98 + i)} "{("&" + chr(97 + i) + ";") * 10}">' for i in range(9)) + "]>")
_DOCTYPES = {
    "entity bomb": (_BOMB, "&j;"),
    "external entity": (f'<!DOCTYPE mml:Mission [<!ENTITY x SYSTEM "file://{CANARY}/secret.txt">]>', "&x;"),
    "external DTD": ('<!DOCTYPE mml:Mission SYSTEM "http://127.0.0.1:9/evil.dtd">', None),
    "parameter entity": (f'<!DOCTYPE mml:Mission [<!ENTITY % p SYSTEM "file://{CANARY}/secret.txt"> %p;]>', None),
    "internal entity": ('<!DOCTYPE mml:Mission [<!ENTITY x "FZENTITY">]>', "&x;"),
    "lower-case doctype": ('<!doctype mml:Mission [<!entity x "FZENTITY">]>', None),
}


def doctype(tree, rng) -> Change:
    """Insert a DOCTYPE after the XML declaration: an entity bomb, an external entity reading the canary's secret,
    an external DTD, a parameter entity; entity references go into the mission's name."""
    how = rng.choice(sorted(_DOCTYPES))
    decl, ref = _DOCTYPES[how]
    root = tree.getroot()
    if ref:
        root.set("name", "@ENTREF@")

    def raw(data: bytes) -> bytes:
        head, sep, rest = data.partition(b"?>")
        out = head + sep + b"\n" + decl.encode() + rest
        return out.replace(b'"@ENTREF@"', f'"{ref}"'.encode()) if ref else out

    return Change("doctype", f"DOCTYPE with {how}" + (f", {ref} in the mission name" if ref else ""), raw=raw)


def garbage(tree, rng) -> Change:
    """Bytes that are not a mission: truncated, empty, binary, another encoding than declared, a bare root."""
    how = rng.choice(("truncate", "truncate", "empty", "binary", "utf-16 declared utf-8", "bare root",
                      "two roots", "not xml", "bom"))
    cut = rng.random()
    junk = bytes(rng.getrandbits(8) for _ in range(512))

    def raw(data: bytes) -> bytes:
        if how == "truncate":
            return data[:int(len(data) * cut)]
        return {"empty": b"", "binary": junk,
                "utf-16 declared utf-8": data.decode("utf-8").encode("utf-16"),
                "bare root": b'<?xml version="1.0"?><mml:Mission xmlns:mml="http://flyaq.org/mml/1.0"/>',
                "two roots": data + data.partition(b"?>")[2],
                "not xml": b"name: public_event\ndrones: [d1, d2]\n",
                "bom": b"\xef\xbb\xbf" + data}[how]

    return Change("garbage", f"{how}" + (f" at {cut:.0%}" if how == "truncate" else ""), raw=raw)


OPERATORS = {
    "delete": delete_element,
    "duplicate": duplicate_element,
    "retype": retype_element,
    "extreme-number": extreme_number,
    "broken-reference": break_reference,
    "hostile-string": hostile_string,
    "deep-nesting": deep_nesting,
    "huge-list": huge_list,
    "doctype": doctype,
    "garbage": garbage,
}
CLASSES = tuple(OPERATORS)


def mutate(data: bytes, kind: str, rng: random.Random) -> tuple[bytes, Change]:
    """Apply one operator of class ``kind`` to the mission ``data`` (trusted bytes of a bundled example); return
    the mutated bytes and the change."""
    parser = etree.XMLParser(resolve_entities=False, no_network=True)
    tree = etree.ElementTree(etree.fromstring(data, parser))
    change = OPERATORS[kind](tree, rng)
    return serialise(tree, change), change
