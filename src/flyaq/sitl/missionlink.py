"""The mission protocol as a simulated ArduCopter's MAVLink handlers: MISSION_COUNT, MISSION_ITEM(_INT),
MISSION_REQUEST_LIST, MISSION_REQUEST(_INT), MISSION_CLEAR_ALL go to the transfers of
:class:`flyaq.sitl.mission.MissionProtocol`; MISSION_SET_CURRENT (and MAV_CMD_DO_SET_MISSION_CURRENT /
MISSION_START) move the current item. A new list updates MIS_TOTAL / FENCE_TOTAL / RALLY_TOTAL and the fence;
item 0 of a download is always the vehicle's home, as in ArduPilot.

A mixin of :class:`flyaq.sitl.vehicle.Vehicle`, kept apart so the vehicle's dispatcher stays a table of concerns:
a MISSION_ITEM that is not part of an upload is a guided command, handed to :mod:`flyaq.sitl.guided`.

Example::

    v.handle(peer, mission_count)   # -> MISSION_REQUEST(_INT) 0
    v._set_current(3)               # -> MISSION_CURRENT 3
"""

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from .mission import FENCE, MISSION, RALLY, Item
from .modes import AUTO

__all__ = ["MissionLink"]

M = mavlink


class MissionLink:
    """Mission transfers and the current item of one vehicle; ``home_item`` and ``mission_changed`` are what
    :class:`flyaq.sitl.mission.MissionProtocol` asks of the vehicle."""

    def home_item(self):
        lat, lon = self.home_latlon()
        return Item(0, M.MAV_FRAME_GLOBAL, M.MAV_CMD_NAV_WAYPOINT, lat, lon, self.home_alt)

    def mission_changed(self, mission_type):
        if mission_type in (MISSION, M.MAV_MISSION_TYPE_ALL):
            self.params.set("MIS_TOTAL", max(len(self.store.items[MISSION]) - 1, 0))
            if self.mode != AUTO:
                self.mission_seq = 1
            self.item_state = None
            self.jumps = {}
            self.on_mission_current()
        if mission_type in (FENCE, M.MAV_MISSION_TYPE_ALL):
            self.params.set("FENCE_TOTAL", len(self.store.items[FENCE]))
            self.rebuild_fence()
        if mission_type in (RALLY, M.MAV_MISSION_TYPE_ALL):
            self.params.set("RALLY_TOTAL", len(self.store.items[RALLY]))
        self.emit("mission_changed", mission_type=mission_type,
                  count=len(self.store.items[mission_type if mission_type in self.store.items else MISSION]))

    def _on_MISSION_COUNT(self, peer, m):
        self.missions.on_count(peer, m)

    def _on_MISSION_ITEM(self, peer, m):
        if self.missions.on_item(peer, m):
            return
        if m.current in (2, 3):
            self._guided_item(peer, m)

    _on_MISSION_ITEM_INT = _on_MISSION_ITEM

    def _on_MISSION_REQUEST_LIST(self, peer, m):
        self.missions.on_request_list(peer, m)

    def _on_MISSION_REQUEST(self, peer, m):
        self.missions.on_request(peer, m)

    _on_MISSION_REQUEST_INT = _on_MISSION_REQUEST

    def _on_MISSION_CLEAR_ALL(self, peer, m):
        self.missions.on_clear_all(peer, m)

    def _on_MISSION_SET_CURRENT(self, peer, m):
        self._set_current(m.seq)

    def _set_current(self, seq):
        n = len(self.store.items[MISSION])
        if not 0 <= seq < max(n, 1):
            return False
        self.mission_seq = max(int(seq), 1)
        self.item_state = None
        self.mission_done = False
        self.last_mission_current = None
        self.on_mission_current()
        return True
