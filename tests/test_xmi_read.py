"""flyaq.models.reader (flyaq.xmiread): the fast reader gives the model pyecore's reader gives, and leaves everything
else to pyecore."""

from pathlib import Path

import pytest

from flyaq.models import reader
from flyaq.models.xmlsafe import safe_parse
from flyaq.errors import ModelError
from flyaq.workspace import Workspace

from helpers.xmi import BUNDLED_MISSIONS as EXAMPLES, output_models


def _load_both(path, exts, monkeypatch):
    """The root loaded by the fast reader and by pyecore's (each in its own workspace)."""
    fast_ws, slow_ws = Workspace(extension_dirs=exts), Workspace(extension_dirs=exts)
    fast = fast_ws.load(path)
    monkeypatch.setattr(reader, "read", lambda packages, tree: None)
    slow = slow_ws.load(path)
    monkeypatch.undo()
    return (fast_ws, fast), (slow_ws, slow)


@pytest.mark.parametrize("path,exts", EXAMPLES, ids=[p.parent.name for p, _ in EXAMPLES])
def test_fast_reader_gives_pyecores_model_for_every_output(path, exts, tmp_path, monkeypatch):
    ws, models = output_models(path, exts)
    for name, root in models.items():
        ws.models.save(root, tmp_path / f"{name}.xmi")
        # in scope, the fast path is taken; a trace's sources and targets are hrefs into the other files, which
        # the fast reader leaves to pyecore's
        with open(tmp_path / f"{name}.xmi", "rb") as f:
            taken = reader.read({p.nsURI: p for p in ws.models.packages.values()}, safe_parse(f)) is not None
        assert taken == (name != "trace"), name
        (fws, fast), (sws, slow) = _load_both(tmp_path / f"{name}.xmi", exts, monkeypatch)
        assert fast.eResource is not None and fast.eResource.uri.normalize().endswith(f"{name}.xmi")
        # what pyecore's API offers on a loaded model works on the fast one
        for obj in fast.eAllContents():
            assert obj.eResource is fast.eResource
        # saved again, both give the same bytes: same elements, values, references and features set, in order
        fws.models.save(fast, tmp_path / f"{name}.fast.xmi")
        sws.models.save(slow, tmp_path / f"{name}.slow.xmi")
        assert (tmp_path / f"{name}.fast.xmi").read_bytes() == (tmp_path / f"{name}.slow.xmi").read_bytes(), name


def _read(tmp_path, text):
    p = tmp_path / "m.xmi"
    p.write_text(text)
    ws = Workspace()
    with open(p, "rb") as f:
        return ws, p, reader.read({q.nsURI: q for q in ws.models.packages.values()}, safe_parse(f))


HEAD = ('<?xml version="1.0" encoding="UTF-8"?>\n<qbl:BehaviourModel xmlns:xmi="http://www.omg.org/XMI" '
        'xmlns:qbl="http://flyaq.org/qbl/1.0" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" '
        'xmi:version="2.0" mission="m">')


@pytest.mark.parametrize("body", [
    '<drones name="d1" xmi:id="x"/>',                                       # ids
    '<drones name="d1" colour="red"/>',                                     # unknown attribute
    '<behaviours drone="other.xmi#//@drones.0"/>',                           # a reference to another file
    '<behaviours drone="//@drones.7"/>',                                     # a dangling reference
    '<behaviours><states name="s" phase="flying"/></behaviours>',            # unknown enumeration literal
    '<drones name="d1"><home longitude="east"/></drones>',                   # a value that does not convert
    '<behaviours><transitions><operation xsi:type="qbl:Hovering"/></transitions></behaviours>',  # unknown class
])
def test_anything_out_of_scope_is_left_to_pyecore(body, tmp_path):
    ws, p, root = _read(tmp_path, HEAD + body + "</qbl:BehaviourModel>\n")
    assert root is None
    # and pyecore's reader then decides: a one-line error, or the model
    try:
        ws.load(p)
    except ModelError as exc:
        assert "\n" not in str(exc)


def test_a_doctype_is_refused_before_either_reader(tmp_path):
    p = tmp_path / "m.xmi"
    p.write_text('<?xml version="1.0"?><!DOCTYPE x [<!ENTITY e "boom">]>' + HEAD[HEAD.index("<qbl:"):] + "&e;"
                 "</qbl:BehaviourModel>")
    with pytest.raises(ModelError, match="DOCTYPE"):
        Workspace().load(p)
