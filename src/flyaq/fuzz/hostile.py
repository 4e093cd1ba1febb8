"""Hostile strings a mission file may carry, and the markers that show one of them became active.

A mission arrives by mail: every string in it may be written by an attacker. Each string below targets one output
context (Jinja2 template source, HTML, JavaScript, file names, Python literals, terminal output, format strings).
Where a string would act, it leaves a marker the fuzzer can look for afterwards:

- ``FZEVAL``: only a template engine evaluating ``'FZ' ~ 'EVAL'`` writes it;
- ``PWNED`` as ``document.title`` (and ``FZJSEVAL`` in the DOM): only a script that ran in the browser sets it;
- ``@CANARY@/...``: folders a template or a Python break-out would create (the placeholder is replaced with the
  variant's canary folder before the file is written);
- an escape character on stdout or stderr: only a raw model string reaching the terminal puts it there.

Strings with characters XML 1.0 does not allow (ESC, BEL, NUL) cannot be written as XML; they are planted as raw
bytes and a mission holding them must be refused.

>>> "{{ 'FZ' ~ 'EVAL' }}" in HOSTILE_STRINGS
True
"""

from __future__ import annotations

__all__ = ["CANARY", "HOSTILE_STRINGS", "RAW_HOSTILE", "EVAL_MARKERS", "TERMINAL_ESCAPES", "PY_BREAKOUT_TARGET",
           "RICH_MARKER"]

# replaced with the absolute path of the variant's canary folder in the bytes of the mutated file
CANARY = "@CANARY@"
# the folder a Python break-out from a string literal in a generated script would create
PY_BREAKOUT_TARGET = "py-pwned"
# rich console markup: printed as markup, "[red]" disappears before the marker
RICH_MARKER = "FZMARK"

HOSTILE_STRINGS = (
    # Jinja2 template source
    "{{ 6*7 }}",
    "{{ 'FZ' ~ 'EVAL' }}",
    "{% for x in 'ab' %}FZ{% endfor %}EVAL",
    f"{{{{ lipsum.__globals__.os.makedirs('{CANARY}/pwned') }}}}",
    # HTML and JavaScript (folium puts tooltips in JS template literals, Leaflet renders them as HTML)
    "</script><script>document.title='PWNED'</script>",
    "<img src=x onerror=\"document.title='PWNED'\">",
    "<svg onload=\"document.title='PWNED'\"></svg>",
    "${document.title='PWNED'}",
    "${'FZJS'+'EVAL'}",
    "`;document.title='PWNED';`",
    "\";document.title='PWNED';//",
    "';document.title='PWNED';//",
    "--></style></title><script>document.title='PWNED'</script>",
    # file names
    "../../pwned",
    "../../../pwned",
    f"{CANARY}/pwned-abs",
    "a/b",
    ".",
    "..",
    "CON",
    "x" * 300,
    # Python literals in the generated scripts
    f"x'); __import__('os').makedirs('{CANARY}/{PY_BREAKOUT_TARGET}'); ('",
    f"x\"\"\"); __import__('os').makedirs('{CANARY}/{PY_BREAKOUT_TARGET}'); (\"\"\"",
    "'", '"', "\\", "\\'", "'''", '"""', "x\\",
    # terminal: rich markup, a C1 control sequence introducer (allowed in XML 1.0)
    f"[red]{RICH_MARKER}[/red]",
    "[link=file:///etc/passwd]FZ[/link]",
    "\u009b31mFZ\u009b0m",
    # line structure, format strings, matplotlib mathtext, Unicode
    "two\nlines",
    "cr\r\nlf",
    "tab\there",
    "%s%n%x%d",
    "{0.__class__}{}",
    "$\\fz{$",
    "$x^$",
    "\u202eevil\u202c.exe",
    "\u200b",
    "\ufeffbom",
    "名前",
    " ",
    "",
    # size: a 5 MB name (inside the 64 MiB input cap)
    "n" * 5_000_000,
)

# not XML 1.0 characters: planted as raw bytes, the mission must be refused
RAW_HOSTILE = (
    b"\x1b]0;PWNED\x07",
    b"\x1b[31mFZ\x1b[0m",
    b"nul\x00name",
    b"bad\xff\xfeutf8",
)

# text only an evaluating template, entity expansion or external read writes into an output
EVAL_MARKERS = (b"FZEVAL", b"FZSECRET", b"FZENTITY", b"FZJSEVAL")
# characters that must never reach a terminal from a model string
TERMINAL_ESCAPES = ("\x1b", "\x9b", "\x07")
