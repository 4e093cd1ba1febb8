"""A MAVProxy module that runs commands once the vehicle link is up.

MAVProxy runs ``--cmd`` commands before the first heartbeat, when a ``wp load`` has no vehicle to talk to, and in
``--daemon --non-interactive`` mode it reads no standard input. Load this module and queue commands with it::

    mavproxy.py --master=tcp:127.0.0.1:5760 --out=udp:127.0.0.1:14550 --daemon --non-interactive \\
        --load-module=flyaq.sitl.mavproxy_afterlink --cmd="afterlink wp load mission.txt"

``afterlink CMD`` runs ``CMD`` (through MAVProxy's own input queue) after the first vehicle heartbeat; once the link
is up it runs at once. Only MAVProxy imports this module (MAVProxy's ``module load`` also tries plain module names).
"""

__all__ = ["init"]


def init(mpstate):
    from MAVProxy.modules.lib import mp_module
    from pymavlink import mavutil

    class AfterLink(mp_module.MPModule):
        def __init__(self, mpstate):
            super().__init__(mpstate, "afterlink", "run commands once the vehicle link is up")
            self.pending = []
            self.linked = False
            self.add_command("afterlink", self.cmd_afterlink, "afterlink <command>: run it once the link is up")

        def cmd_afterlink(self, args):
            line = " ".join(args)
            if not line:
                print("usage: afterlink <command>")
            elif self.linked:
                self.mpstate.functions.process_stdin(line)
            else:
                self.pending.append(line)

        def mavlink_packet(self, m):
            if self.linked or m.get_type() != "HEARTBEAT":
                return
            if m.type == mavutil.mavlink.MAV_TYPE_GCS or m.autopilot == mavutil.mavlink.MAV_AUTOPILOT_INVALID:
                return
            self.linked = True
            for line in self.pending:
                self.mpstate.functions.process_stdin(line)
            self.pending = []

    return AfterLink(mpstate)
