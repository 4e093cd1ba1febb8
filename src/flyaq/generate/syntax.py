"""The syntax check of generated scripts by skeleton: what is proved once per template shape is not compiled again.

A script must compile (a template bug must not produce a broken script), but compiling 100 scripts of 530 states
each costs seconds. Each state is a :class:`~flyaq.generate.skeleton.Skeleton`: template text with holes filled by
the generator's own filters. :func:`verify` proves, once per skeleton, that *every* filling compiles:

- the skeleton with each hole replaced by a canonical token compiles (a state as a module, a fragment such as a
  GoTo as the body of ``def _(m):`` with flat lines, as ``render._fragment_pattern`` asks);
- each ``py`` hole (an ASCII literal: a number, string, ``True``/``False``/``None`` or a bracketed display, one
  line) stands where any expression may: between one of ``( [ { , = :`` or ``return`` and one of ``) ] } , :`` or
  the end of the line, at a bracket depth of at most 100 (a literal is nested at most 51 deep), so one literal can
  replace another; its canonical ``0`` compiling there shows the place is read, never assigned, deleted or named;
- each ``ident`` hole (a non-keyword ASCII identifier) names a function: ``def NAME(``, where only ``__debug__``
  would be refused (checked when filling);
- each ``label`` hole (letters, digits, ``_ . -``) is inside a comment;
- each ``block`` hole is whole lines, a placeholder statement ``_flyaq_fragment_<k> = 0`` that is a local variable
  of a top-level function (a statement of a function body): a fragment proved on its own (complete flat
  statements) may replace it, as ``render._check_script`` argues;
- the template text has no backslash (no line continuation can join a hole to a neighbour), no ``global`` or
  ``nonlocal``, no ``_flyaq_`` name and no ``match``/``case`` (whose mapping patterns refuse duplicate literal keys).

Anything else, and any step that fails, leaves the skeleton unproved: its scripts are compiled whole.

>>> verify(skel, "state", filters)     # doctest: +SKIP
Proof(blocks=(('parts', ('i', 0), ('a', 'op_code')),), idents=(('s', ('a', 'func')),))
"""

from __future__ import annotations

import io
import re
import tokenize
from dataclasses import dataclass

__all__ = ["Proof", "verify", "locals_of", "FRAGMENT_LINE", "PLACEHOLDER"]

# a flat line: printable ASCII, no leading blank (no tab, form feed, carriage return or other line break)
FRAGMENT_LINE = re.compile(r"[\x21-\x7e][\x20-\x7e]*\Z")
PLACEHOLDER = "_flyaq_fragment_"
_UNSAFE_TEXT = re.compile(r"\\|_flyaq_|\b(?:global|nonlocal)\b")
_SOFT = frozenset(("match", "case", "type", "__future__"))
_BEFORE = frozenset(("(", "[", "{", ",", "=", ":", "return"))
_AFTER = frozenset((")", "]", "}", ",", ":"))
_MAX_DEPTH = 100
_CO_VARARGS, _CO_VARKEYWORDS = 0x04, 0x08
_SKIP = (tokenize.NL, tokenize.COMMENT, tokenize.INDENT, tokenize.DEDENT)


@dataclass(frozen=True)
class Proof:
    """A skeleton proved to compile for every filling whose ``blocks`` (paths of the fragments it indents) are
    proved fragments and whose ``idents`` (paths) are not ``__debug__``."""

    blocks: tuple
    idents: tuple


def locals_of(module) -> set:
    """Local variables (not parameters) of the module's top-level functions."""
    out = set()
    for const in module.co_consts:
        if hasattr(const, "co_varnames"):
            nargs = (const.co_argcount + const.co_kwonlyargcount + bool(const.co_flags & _CO_VARARGS)
                     + bool(const.co_flags & _CO_VARKEYWORDS))
            out.update(const.co_varnames[nargs:])
    return out


def _kind(hole, filters):
    """'py', 'ident', 'label' or 'block' for a hole of one of the generator's filters on a context path."""
    if type(hole) is tuple or type(hole.base) is not tuple or hole.kwargs:
        return None
    for kind in ("py", "ident", "label"):
        if hole.func is filters[kind] and not hole.args:
            return kind
    if hole.func is filters["block"] and len(hole.args) == 1 and type(hole.args[0]) is int and hole.args[0] >= 0:
        return "block"
    return None


def _canonical(skel, filters):
    """(text, [(kind, offset, token, hole)]) or None."""
    text = [skel.literals[0]]
    holes = []
    offset = len(skel.literals[0])
    for k, hole in enumerate(skel.holes):
        kind = _kind(hole, filters)
        if kind is None:
            return None
        if kind == "block":
            before, after = "".join(text), skel.literals[k + 1]
            if (before and not before.endswith("\n")) or (after and not after.startswith("\n")):
                return None
            token = " " * hole.args[0] + f"{PLACEHOLDER}{k} = 0"
        else:
            token = {"py": "0", "ident": f"_flyaq_name_{k}", "label": "x"}[kind]
        holes.append((kind, offset, token, hole))
        text.append(token)
        text.append(skel.literals[k + 1])
        offset += len(token) + len(skel.literals[k + 1])
    return "".join(text), holes


def _tokens(text):
    """[(type, string, start offset, end offset, bracket depth before it)]."""
    starts = [0]
    for line in text.splitlines(keepends=True):
        starts.append(starts[-1] + len(line))
    out, depth = [], 0
    for tok in tokenize.generate_tokens(io.StringIO(text).readline):
        if tok.type == tokenize.ENDMARKER:
            break
        start = starts[tok.start[0] - 1] + tok.start[1]
        end = starts[tok.end[0] - 1] + tok.end[1]
        out.append((tok.type, tok.string, start, end, depth))
        if tok.type == tokenize.OP and tok.string in "([{":
            depth += 1
        elif tok.type == tokenize.OP and tok.string in ")]}":
            depth -= 1
    return out


def _neighbour(tokens, i, step):
    i += step
    while 0 <= i < len(tokens) and tokens[i][0] in _SKIP:
        i += step
    return tokens[i] if 0 <= i < len(tokens) else None


def _places_ok(text, holes):
    tokens = _tokens(text)
    if any(t[0] == tokenize.NAME and t[1] in _SOFT for t in tokens):
        return False
    at = {t[2]: i for i, t in enumerate(tokens)}
    for kind, offset, token, _ in holes:
        if kind == "label":
            if not any(t[0] == tokenize.COMMENT and t[2] <= offset and offset + len(token) <= t[3] for t in tokens):
                return False
            continue
        if kind == "block":
            continue  # proved by the placeholder's being a local variable (see verify)
        i = at.get(offset)
        if i is None or tokens[i][1] != token or tokens[i][3] != offset + len(token):
            return False
        before, after = _neighbour(tokens, i, -1), _neighbour(tokens, i, 1)
        if before is None or after is None:
            return False
        if kind == "py":
            if tokens[i][4] > _MAX_DEPTH or before[1] not in _BEFORE or before[0] not in (tokenize.OP, tokenize.NAME):
                return False
            if not (after[0] == tokenize.NEWLINE or (after[0] == tokenize.OP and after[1] in _AFTER)):
                return False
        elif kind == "ident" and not (before[1] == "def" and after[1] == "("):
            return False
    return True


def verify(skel, what: str, filters) -> Proof | None:
    """A :class:`Proof` that every filling of ``skel`` compiles, or None. ``what``: 'state' (a module of top-level
    statements) or 'fragment' (flat statements of a function body, one indent); ``filters``: the generator's
    filter functions by name (py, ident, label, block)."""
    if any(_UNSAFE_TEXT.search(lit) for lit in skel.literals):
        return None
    canon = _canonical(skel, filters)
    if canon is None:
        return None
    text, holes = canon
    blocks = [h for h in holes if h[0] == "block"]
    try:
        if what == "fragment":
            # a fragment is used without its trailing line breaks (no hole's value has a line break)
            lines = text.rstrip("\n").split("\n")
            if blocks or not all(FRAGMENT_LINE.match(line) for line in lines):
                return None
            compile("def _(m):\n" + "\n".join("    " + line for line in lines) + "\n", "<skeleton>", "exec")
        else:
            module = compile(text, "<skeleton>", "exec")
            if {f"{PLACEHOLDER}{k}" for k, h in enumerate(skel.holes) if _kind(h, filters) == "block"} \
                    - locals_of(module):
                return None
        if not _places_ok(text, holes):
            return None
    except (SyntaxError, ValueError, tokenize.TokenError, IndentationError):
        return None
    return Proof(blocks=tuple(h[3].base for h in blocks),
                 idents=tuple(h[3].base for h in holes if h[0] == "ident"))
