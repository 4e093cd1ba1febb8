"""Model strings as data in every output context: one small pure function per context, used by every writer.

A mission file is untrusted input (it arrives by mail), so a name chosen in a model reaches HTML, JavaScript, the
terminal, a plot or a file name only through the function for that context, never as markup, template source or a
path of its own. No writer escapes on its own: a context gets one function here, tested once.

>>> html_text("<b>d1</b> & co")
'&lt;b&gt;d1&lt;/b&gt; &amp; co'
>>> file_slugs(["d1", "D1", "../../x"])
(['d1', 'd1_2', 'x'], [('D1', 'd1_2')])
"""

from __future__ import annotations

import html
import json
import keyword
import re
import unicodedata

__all__ = ["MAX_NAME_LENGTH", "SLUG_LENGTH", "RESERVED", "html_text", "html_attr", "js_string", "script_json",
           "terminal_text", "plot_text", "visible_controls", "file_slug", "file_slugs", "name_prefix"]

# The longest name any element may have (validation refuses longer ones): long enough for any real label, short
# enough that a name cannot fill an error line, a table or a file system's name limit.
MAX_NAME_LENGTH = 200
# File-name slugs stay well under every file system's limit, with room for a collision suffix and an extension.
SLUG_LENGTH = 40
# Names a slug must never take: the scripts' own runtime and files beside them, and Windows device names.
RESERVED = frozenset(
    {"flyaq_runtime", "ground", "swarm", "scripts", "con", "prn", "aux", "nul"}
    | {f"com{i}" for i in range(10)}
    | {f"lpt{i}" for i in range(10)}
)

# what must not appear raw inside a <script> element (it could close it or open a comment) or in JavaScript source
# (U+2028/U+2029 end a line in JavaScript before ES2019)
_SCRIPT_UNSAFE = {"<": "\\u003c", ">": "\\u003e", "&": "\\u0026", "\u2028": "\\u2028", "\u2029": "\\u2029"}
_SCRIPT_UNSAFE_RE = re.compile("[<>&\u2028\u2029]")
_RICH_TAG = re.compile(r"(\\*)(\[[a-z#/@][^[]*?])")


def html_text(text) -> str:
    """``text`` as the content of an HTML element: ``&``, ``<`` and ``>`` as character references.

    >>> html_text("</script><script>x</script>")
    '&lt;/script&gt;&lt;script&gt;x&lt;/script&gt;'
    """
    return html.escape(str(text), quote=False)


def html_attr(text) -> str:
    """``text`` as a double- or single-quoted HTML attribute value (quotes escaped as well as ``& < >``).

    >>> html_attr('x" onerror="alert(1)')
    'x&quot; onerror=&quot;alert(1)'
    """
    return html.escape(str(text), quote=True)


def _script_safe(source: str) -> str:
    return _SCRIPT_UNSAFE_RE.sub(lambda m: _SCRIPT_UNSAFE[m.group(0)], source)


def js_string(text) -> str:
    """``text`` as a JavaScript string literal (JSON) that is also safe inside a ``<script>`` element.

    >>> js_string("</script>${x}")
    '"\\\\u003c/script\\\\u003e${x}"'
    """
    return _script_safe(json.dumps(str(text), ensure_ascii=False))


def script_json(data) -> str:
    """``data`` (plain JSON values) as a JSON document safe inside ``<script type="application/json">``: every
    string is escaped as :func:`js_string` escapes it.

    >>> script_json({"name": "<img src=x>"})
    '{"name": "\\\\u003cimg src=x\\\\u003e"}'
    """
    return _script_safe(json.dumps(data, ensure_ascii=False, allow_nan=False))


def _visible(ch: str) -> str:
    code = ord(ch)
    return f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}"


def visible_controls(text) -> str:
    """``text`` with control and format characters (ANSI escapes, newlines, bidirectional overrides) written as
    ``\\x..`` / ``\\u....`` so that a name cannot move the cursor, recolour a terminal or reorder a line.

    >>> visible_controls("\\x1b[31mred\\u202e")
    '\\\\x1b[31mred\\\\u202e'
    """
    text = str(text)
    if text.isprintable():
        return text
    return "".join(ch if ch.isprintable() or ch == " " else _visible(ch) for ch in text)


def terminal_text(text, *, markup: bool = True) -> str:
    """``text`` for the terminal: controls made visible (:func:`visible_controls`) and, when the line is printed
    with rich markup (``markup=True``: a table cell, a ``console.print`` of a markup string), ``[...]`` escaped so
    rich shows it instead of styling with it.

    >>> terminal_text("[red]x[/red]\\x1b[2J")
    '\\\\[red]x\\\\[/red]\\\\x1b[2J'
    >>> terminal_text("[red]x", markup=False)
    '[red]x'
    """
    shown = visible_controls(text)
    if not markup:
        return shown
    # rich reads '[' followed by a tag-like run as markup, and backslashes just before it as escapes: those
    # brackets get a backslash, and the backslashes before them are doubled (rich.markup.escape does the same but
    # also doubles a trailing backslash, which then prints twice)
    return _RICH_TAG.sub(lambda m: m.group(1) * 2 + "\\" + m.group(2), shown)


def plot_text(text) -> str:
    """``text`` for a matplotlib label: every ``$`` escaped so that no part of a name is parsed as mathtext (a
    name could crash the renderer or draw as math), controls made visible.

    >>> plot_text("$x^2$ \\\\$")
    '\\\\$x^2\\\\$ \\\\\\\\$'
    """
    return visible_controls(text).replace("$", "\\$")


def name_prefix(name, limit: int = 40) -> str:
    """The start of a (possibly huge) name for an error line: at most ``limit`` characters, controls visible.

    >>> name_prefix("x" * 500, 8)
    'xxxxx...'
    """
    text = visible_controls(str(name)[: limit * 2])
    return text if len(text) <= limit and len(str(name)) <= limit else text[: limit - 3] + "..."


def _ascii_word(name) -> str:
    text = unicodedata.normalize("NFKD", str(name)).encode("ascii", "ignore").decode("ascii")
    return re.sub(r"[^A-Za-z0-9]+", "_", text).strip("_").lower()


def _base_slug(name, default: str) -> str:
    stem = _ascii_word(str(name)[: SLUG_LENGTH * 8])[:SLUG_LENGTH].strip("_") or default
    if stem[0].isdigit():
        stem = f"{default[0]}_{stem}"[:SLUG_LENGTH].strip("_")
    if keyword.iskeyword(stem) or keyword.issoftkeyword(stem) or stem in RESERVED:
        stem += "_"
    return stem


def file_slug(name, taken: set, default: str = "drone") -> str:
    """A safe file-name stem for ``name``, unique within ``taken`` (which it updates): lower-case ASCII letters,
    digits and ``_``, starting with a letter or ``_`` (so a drone's slug is also the Python identifier of its
    script), at most :data:`SLUG_LENGTH` characters plus a collision suffix, never empty, a keyword or
    :data:`RESERVED`. Names that slug alike get ``_2``, ``_3``... in the order they are asked for.

    >>> taken = set()
    >>> [file_slug(n, taken) for n in ("d1", "D1", "/tmp/abs", "", "class", "1abc")]
    ['d1', 'd1_2', 'tmp_abs', 'drone', 'class_', 'd_1abc']
    """
    stem = _base_slug(name, default)
    cand, n = stem, 1
    while cand in taken:
        n += 1
        cand = f"{stem}_{n}"
    taken.add(cand)
    return cand


def file_slugs(names, default: str = "drone") -> tuple[list, list]:
    """(slugs, renamed) for ``names`` in model order: ``renamed`` lists (name, slug) for every name that had to
    take a suffix because an earlier name slugged alike, for the caller to report.

    >>> file_slugs(["a b", "A-B", "c"])
    (['a_b', 'a_b_2', 'c'], [('A-B', 'a_b_2')])
    """
    taken: set = set()
    slugs, renamed = [], []
    for name in names:
        slug = file_slug(name, taken, default)
        if slug != _base_slug(name, default):
            renamed.append((name, slug))
        slugs.append(slug)
    return slugs, renamed
