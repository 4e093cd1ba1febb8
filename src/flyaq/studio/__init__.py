"""``flyaq studio``: define, plan and watch a mission in the browser (a local web application).

For operators who are not programmers: the mission is drawn on a map (task zones, no-fly zones, obstacles, drones
at their homes), its elements are edited in forms made from the metamodel (an extension's classes included), its
tasks ordered in a small dependency-graph view, and every edit is checked by ``flyaq validate``'s rules. Plan runs
``flyaq transform`` and the independent checker and shows the plan; Watch replays a recorded flight or, with Live,
follows a running ``flyaq simulate``. The browser side only draws: loading, validation, transformation, checking
and export are the project's own Python code.

Modules: :mod:`.modeljson` (models and metamodels as JSON), :mod:`.edits` and :mod:`.graphedit` (edit steps),
:mod:`.session` (the mission, its file, undo/redo), :mod:`.planview` (plan and flight as JSON), :mod:`.live`
(server-sent events of a running simulation), :mod:`.guard` (token, Host, origin, CSP), :mod:`.app` (the
application: routes from :mod:`.assets`, :mod:`.mission_routes` and :mod:`.plan_routes`, failures answered by
:mod:`.http`), :mod:`.cli` (the command). GeoJSON and KML are imported by :mod:`flyaq.importing`, as ``flyaq
import --into`` does.

>>> # flyaq studio examples/public_event/mission.xmi --no-browser
"""

__all__ = ["create_app", "Session"]


def __getattr__(name):
    # the web stack is imported only when the studio is used, not by every flyaq command
    if name == "create_app":
        from .app import create_app

        return create_app
    if name == "Session":
        from .session import Session

        return Session
    raise AttributeError(name)
