"""The MAVLink parameter protocol of a simulated ArduCopter: PARAM_REQUEST_LIST, PARAM_REQUEST_READ (by index
or name) and PARAM_SET, answered with PARAM_VALUE over the vehicle's :class:`flyaq.sitl.params.ParamTable`.

A mixin of :class:`flyaq.sitl.vehicle.Vehicle`, kept apart because the protocol is the same whatever the
parameters mean; the few that take effect at once do so here (SR0_* stream rates) or where they are read. As
ArduPilot: unknown names and non-finite values are ignored silently, and a value set is broadcast to every peer.
SIM_SPEEDUP is fixed for a run: setting it echoes the value in force.

Example::

    v.handle(peer, param_set)   # -> PARAM_VALUE to all peers, a ``param`` event
"""

import math

from .telemetry import STREAM_GROUPS

__all__ = ["ParamProtocol", "param_name"]


def param_name(pid):
    """The name in a MAVLink param_id (bytes or str, NUL-padded to 16)."""
    if isinstance(pid, bytes):
        pid = pid.decode("ascii", "ignore")
    return pid.split("\0", 1)[0].strip()


class ParamProtocol:
    """PARAM_* messages of one vehicle."""

    def _on_PARAM_REQUEST_LIST(self, peer, m):
        for i in range(len(self.params)):
            self._send_param(peer, i)

    def _send_param(self, peer, index, broadcast=False):
        name, value, ptype = self.params.entry(index)
        msg = self.mav.param_value_encode(name.encode(), value, ptype, len(self.params), index)
        if broadcast:
            self.broadcast(msg, droppable=False)
        else:
            self.reply(peer, msg)

    def _on_PARAM_REQUEST_READ(self, peer, m):
        if m.param_index >= 0:
            if m.param_index < len(self.params):
                self._send_param(peer, m.param_index)
            return
        name = param_name(m.param_id)
        if name in self.params.index:
            self._send_param(peer, self.params.index[name])

    def _on_PARAM_SET(self, peer, m):
        name = param_name(m.param_id)
        if name not in self.params.index or not math.isfinite(m.param_value):
            return  # ArduPilot silently ignores unknown parameters
        if name == "SIM_SPEEDUP":
            index = self.params.index[name]  # the speed-up is fixed for the run: echo the value in force
        else:
            index, _, _ = self.params.set(name, m.param_value)
        if name.startswith("SR0_"):
            for param, names in STREAM_GROUPS.values():
                if param == name:
                    for n in names:
                        self._set_stream(n, self._period(self.params[name]))
        self._send_param(peer, index, broadcast=True)
        self.emit("param", name=name, value=self.params[name])
