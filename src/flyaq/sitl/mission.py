"""Mission, fence and rally storage and the MAVLink mission micro-protocol (upload, download, clear, set-current).

Items are kept as :class:`Item` with positions in floating degrees (doubles: no loss either way) and converted per
message: MISSION_ITEM carries float32 degrees, MISSION_ITEM_INT degrees * 1e7 (local frames metres * 1e4). As in
ArduPilot, item 0 of a mission is home: an uploaded item 0 is stored but a download always reports the vehicle's
current home there. Fence (mission_type 1, items 5000-5004) and rally (mission_type 2, item 5100) lists travel by
the same protocol.

Timeouts here run on wall time: the peers are real-time programs whatever the simulation speed-up.

The vehicle asks for items with MISSION_REQUEST (what DroneKit answers) until a peer has shown it speaks the *_INT
messages (it sent MISSION_ITEM_INT or MISSION_REQUEST_INT); from then on it asks that peer with MISSION_REQUEST_INT.

Example (protocol driven by :class:`flyaq.sitl.vehicle.Vehicle`)::

    store = MissionStore()
    store.items[MISSION] = [Item(0, 0, 16, 47.0, 8.0, 0.0), Item(1, 3, 22, 0, 0, 10)]
"""

import time
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import ardupilotmega as mavlink

__all__ = ["Item", "MissionStore", "MissionProtocol", "MISSION", "FENCE", "RALLY", "GLOBAL_FRAMES",
           "RELATIVE_FRAMES"]

MISSION = mavlink.MAV_MISSION_TYPE_MISSION
FENCE = mavlink.MAV_MISSION_TYPE_FENCE
RALLY = mavlink.MAV_MISSION_TYPE_RALLY
ALL = mavlink.MAV_MISSION_TYPE_ALL

GLOBAL_FRAMES = frozenset((0, 3, 5, 6, 10, 11))
RELATIVE_FRAMES = frozenset((3, 6, 10, 11))  # terrain frames are relative: the simulated ground is flat
LOCAL_FRAMES = frozenset((1, 4, 7, 8, 9))

# Commands whose x/y are a position (scaled by 1e7 in MISSION_ITEM_INT); for the others x/y are plain params 5/6,
# whatever the frame says, as ArduPilot decodes them.
LOCATION_COMMANDS = frozenset(list(range(16, 32)) + [80, 81, 82, 84, 85, 179, 189, 192, 195, 201,
                                                      5000, 5001, 5002, 5003, 5004, 5100])

REQUEST_RETRY_S = 0.5
TRANSFER_TIMEOUT_S = 8.0


@dataclass
class Item:
    seq: int
    frame: int
    command: int
    x: float  # latitude (deg) in global frames, else param5
    y: float
    z: float
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    current: int = 0
    autocontinue: int = 1
    mission_type: int = MISSION


def item_from_msg(m):
    """An :class:`Item` from MISSION_ITEM or MISSION_ITEM_INT."""
    x, y = float(m.x), float(m.y)
    if m.get_type() == "MISSION_ITEM_INT" and m.command in LOCATION_COMMANDS:
        if m.frame in GLOBAL_FRAMES:
            x, y = x * 1e-7, y * 1e-7
        elif m.frame in LOCAL_FRAMES:
            x, y = x * 1e-4, y * 1e-4
    return Item(m.seq, m.frame, m.command, x, y, float(m.z), m.param1, m.param2, m.param3, m.param4,
                m.current, m.autocontinue, getattr(m, "mission_type", MISSION))


def item_to_msg(mav, it, target_system, target_component, as_int):
    if as_int:
        if it.command not in LOCATION_COMMANDS:
            x, y = int(round(it.x)), int(round(it.y))
        elif it.frame in GLOBAL_FRAMES:
            x, y = int(round(it.x * 1e7)), int(round(it.y * 1e7))
        elif it.frame in LOCAL_FRAMES:
            x, y = int(round(it.x * 1e4)), int(round(it.y * 1e4))
        else:
            x, y = int(round(it.x)), int(round(it.y))
        return mav.mission_item_int_encode(target_system, target_component, it.seq, it.frame, it.command,
                                           it.current, it.autocontinue, it.param1, it.param2, it.param3, it.param4,
                                           x, y, it.z, it.mission_type)
    return mav.mission_item_encode(target_system, target_component, it.seq, it.frame, it.command, it.current,
                                   it.autocontinue, it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z,
                                   it.mission_type)


@dataclass
class MissionStore:
    """The three item lists of one vehicle."""

    items: dict = field(default_factory=lambda: {MISSION: [], FENCE: [], RALLY: []})
    version: int = 0  # bumped on every change so the autopilot and fence can rebuild derived state

    def replace(self, mission_type, items):
        self.items[mission_type] = list(items)
        self.version += 1

    def clear(self, mission_type):
        types = (MISSION, FENCE, RALLY) if mission_type == ALL else (mission_type,)
        for t in types:
            self.items[t] = []
        self.version += 1


@dataclass
class _Upload:
    peer: object
    mission_type: int
    count: int
    items: list
    target_system: int
    target_component: int
    last_request_wall: float = 0.0
    started_wall: float = 0.0
    last_progress_wall: float = 0.0


class MissionProtocol:
    """Per-vehicle mission transfers. ``vehicle`` provides ``mav``, ``reply(peer, msg)``, ``home_item()``,
    ``mission_changed(mission_type)``, ``set_mission_current(seq)``."""

    def __init__(self, vehicle, store):
        self.v = vehicle
        self.store = store
        self.uploads = {}  # mission_type -> _Upload

    # --- helpers
    def _ack(self, peer, m, result, mission_type):
        self.v.reply(peer, self.v.mav.mission_ack_encode(m.get_srcSystem(), m.get_srcComponent(), result,
                                                         mission_type))

    def _request(self, up):
        now = time.monotonic()
        up.last_request_wall = now
        seq = len(up.items)
        if getattr(up.peer, "speaks_int", False):
            msg = self.v.mav.mission_request_int_encode(up.target_system, up.target_component, seq, up.mission_type)
        else:
            msg = self.v.mav.mission_request_encode(up.target_system, up.target_component, seq, up.mission_type)
        self.v.reply(up.peer, msg)

    def items_for_download(self, mission_type):
        items = list(self.store.items[mission_type])
        if mission_type == MISSION:
            home = self.v.home_item()
            items = [home] + items[1:]
        return items

    # --- messages
    def on_count(self, peer, m):
        mt = getattr(m, "mission_type", MISSION)
        if mt not in self.store.items:
            self._ack(peer, m, mavlink.MAV_MISSION_UNSUPPORTED, mt)
            return
        if m.count == 0:
            self.store.clear(mt)
            self.v.mission_changed(mt)
            self._ack(peer, m, mavlink.MAV_MISSION_ACCEPTED, mt)
            return
        now = time.monotonic()
        up = _Upload(peer, mt, m.count, [], m.get_srcSystem(), m.get_srcComponent(), started_wall=now,
                     last_progress_wall=now)
        self.uploads[mt] = up  # a new MISSION_COUNT restarts any transfer of that type (as ArduPilot does)
        self._request(up)

    def on_item(self, peer, m):
        if m.get_type() == "MISSION_ITEM_INT":
            peer.speaks_int = True
        mt = getattr(m, "mission_type", MISSION)
        up = self.uploads.get(mt)
        if up is None or up.peer is not peer:
            return False  # not part of an upload: the vehicle may treat it as a guided command
        if m.seq != len(up.items):
            return True  # duplicate or out of order: the retry timer asks again for the one we need
        up.items.append(item_from_msg(m))
        up.last_progress_wall = time.monotonic()
        if len(up.items) < up.count:
            self._request(up)
            return True
        del self.uploads[mt]
        self.store.replace(mt, up.items)
        self.v.mission_changed(mt)
        self._ack(peer, m, mavlink.MAV_MISSION_ACCEPTED, mt)
        return True

    def on_request_list(self, peer, m):
        mt = getattr(m, "mission_type", MISSION)
        if mt not in self.store.items:
            self._ack(peer, m, mavlink.MAV_MISSION_UNSUPPORTED, mt)
            return
        n = len(self.items_for_download(mt)) if (self.store.items[mt] or mt == MISSION) else 0
        self.v.reply(peer, self.v.mav.mission_count_encode(m.get_srcSystem(), m.get_srcComponent(), n, mt))

    def on_request(self, peer, m):
        as_int = m.get_type() == "MISSION_REQUEST_INT"
        if as_int:
            peer.speaks_int = True
        mt = getattr(m, "mission_type", MISSION)
        if mt not in self.store.items:
            self._ack(peer, m, mavlink.MAV_MISSION_UNSUPPORTED, mt)
            return
        items = self.items_for_download(mt)
        if not 0 <= m.seq < len(items):
            self._ack(peer, m, mavlink.MAV_MISSION_INVALID_SEQUENCE, mt)
            return
        it = items[m.seq]
        self.v.reply(peer, item_to_msg(self.v.mav, it, m.get_srcSystem(), m.get_srcComponent(), as_int))

    def on_clear_all(self, peer, m):
        mt = getattr(m, "mission_type", MISSION)
        self.store.clear(mt)
        self.v.mission_changed(mt)
        self._ack(peer, m, mavlink.MAV_MISSION_ACCEPTED, mt)

    def poll(self):
        """Resend a lost request; give up a stalled transfer (called every loop iteration)."""
        if not self.uploads:
            return
        now = time.monotonic()
        for mt, up in list(self.uploads.items()):
            if getattr(up.peer, "closed", False) or now - up.last_progress_wall > TRANSFER_TIMEOUT_S:
                del self.uploads[mt]
                if not getattr(up.peer, "closed", False):
                    self.v.reply(up.peer, self.v.mav.mission_ack_encode(
                        up.target_system, up.target_component, mavlink.MAV_MISSION_OPERATION_CANCELLED, mt))
            elif now - up.last_request_wall > REQUEST_RETRY_S:
                self._request(up)
