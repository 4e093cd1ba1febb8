"""The failsafes of a simulated ArduCopter: ground-station heartbeat loss, geofence breach and low battery.

A mixin of :class:`flyaq.sitl.autopilot.Autopilot`, kept apart because each failsafe only watches the vehicle and
answers with a mode change (``set_mode``); none of them steers. Behaviour follows ArduCopter 4.x where a client
can observe it:

- with ``FS_GCS_ENABLE`` set, ``FS_GCS_TIMEOUT`` s without a heartbeat of system ``SYSID_MYGCS`` (after one was
  seen) trigger the GCS failsafe while flying: RTL (1), SmartRTL or RTL (3), SmartRTL or LAND (4), LAND (5);
- with ``FENCE_ENABLE`` = 1 a breach triggers ``FENCE_ACTION`` once per breach, with a STATUSTEXT: RTL (1, 3;
  LAND if RTL is refused), LAND (2, 5) or BRAKE (4); 0 only reports;
- the battery failsafe has two stages, low and critical, each fired once (see :meth:`Failsafes.check_battery`).

Example::

    v.check_fence(); v.check_gcs_failsafe()   # once per physics step while armed or airborne
    v.check_battery()                         # once per step while armed
"""

from .fence import Fence
from .mission import FENCE
from .modes import BRAKE, LAND, RTL, SMART_RTL
from .physics import offset_to_latlon

__all__ = ["Failsafes"]


class Failsafes:
    """GCS, fence and battery failsafes over ``self.params``, ``self.clock`` and the vehicle's mode."""

    def _init_failsafes(self):
        self.fence = Fence()
        self.fence_breached = []
        self.fence_breach_count = 0
        self.fence_breach_time = 0
        self.battery_failsafe = None  # None, 'low' or 'critical': the stage reached (never goes back)
        self.next_battery_check = 0.0
        self.last_gcs_heartbeat = None  # vehicle time of the last heartbeat of SYSID_MYGCS
        self.gcs_failsafe = False

    def check_gcs_failsafe(self):
        """ArduCopter's GCS failsafe (FS_GCS_ENABLE, FS_GCS_TIMEOUT): only once a GCS was heard, only in flight."""
        p = self.params
        action = int(p["FS_GCS_ENABLE"])
        last = self.last_gcs_heartbeat
        if action == 0 or last is None or not self.is_flying():
            self.gcs_failsafe = False
            return
        if self.clock.now - last <= max(p["FS_GCS_TIMEOUT"], 0.1):
            self.gcs_failsafe = False
            return
        if self.gcs_failsafe:
            return  # once per loss, as ArduPilot
        self.gcs_failsafe = True
        self.text(2, "GCS Failsafe")
        self.emit("gcs_failsafe", action=action, **self.position_fields())
        if self.mode in (LAND, SMART_RTL if action in (3, 4) else RTL):
            return
        ok = False
        if action in (3, 4):
            ok, _ = self.set_mode(SMART_RTL, reason="gcs failsafe")
        if not ok and action in (1, 3):
            ok, _ = self.set_mode(RTL, reason="gcs failsafe")
        if not ok:
            self.set_mode(LAND, reason="gcs failsafe")

    def check_fence(self):
        p = self.params
        if not p["FENCE_ENABLE"] or not self.is_flying():
            self.fence_breached = []
            return
        br = self.fence.breaches(self.body.n - self.home_n, self.body.e - self.home_e, self.body.alt, p)
        new = [x for x in br if x not in self.fence_breached]
        self.fence_breached = br
        if not new:
            return
        self.fence_breach_count += 1
        self.fence_breach_time = self.clock.boot_ms()
        self.text(2, "Fence Breached: " + ", ".join(new))
        action = int(p["FENCE_ACTION"])
        self.emit("fence", breach=new, action=action, **self.position_fields())
        if action in (1, 3) and self.mode not in (RTL, LAND):
            ok, _ = self.set_mode(RTL, reason="fence")
            if not ok:
                self.set_mode(LAND, reason="fence")
        elif action in (2, 5) and self.mode != LAND:
            self.set_mode(LAND, reason="fence")
        elif action == 4 and self.mode not in (RTL, LAND, BRAKE):
            self.set_mode(BRAKE, reason="fence")

    def check_battery(self):
        """ArduCopter's battery failsafe: two stages, low (BATT_LOW_VOLT / BATT_LOW_MAH, action BATT_FS_LOW_ACT)
        and critical (BATT_CRT_VOLT / BATT_CRT_MAH, action BATT_FS_CRT_ACT), each fired once, critical after low;
        a threshold of 0 is not used; voltages are compared resting (sag removed, as ArduPilot estimates them).
        An empty pack lands whatever the setting."""
        # Twice a vehicle second is plenty: ArduPilot itself waits seconds before declaring a low battery.
        if self.battery_failsafe == "critical" or not self.is_flying() or self.clock.now < self.next_battery_check:
            return
        self.next_battery_check = self.clock.now + 0.5
        p = self.params
        volt, left = self.resting_voltage(), self.capacity() - self.consumed_mah

        def below(v_param, mah_param):
            return (0 < p[v_param] and volt < p[v_param]) or (0 < p[mah_param] and left < p[mah_param])

        empty = self.battery_remaining_pct() <= 0
        if below("BATT_CRT_VOLT", "BATT_CRT_MAH") or empty:
            stage, act = "critical", int(p["BATT_FS_CRT_ACT"])
        elif self.battery_failsafe is None and below("BATT_LOW_VOLT", "BATT_LOW_MAH"):
            stage, act = "low", int(p["BATT_FS_LOW_ACT"])
        else:
            return
        self.battery_failsafe = stage
        self.text(2, f"Battery 1 is {stage} {volt:.2f}V used {self.consumed_mah:.0f} mAh")
        self.emit("battery_failsafe", stage=stage, action=act, remaining=round(self.remaining_fraction(), 4),
                  **self.position_fields())
        if empty and act == 0:
            act = 1
        self.failsafe_action(act, "battery")

    def failsafe_action(self, act, reason):
        """ArduCopter's FS action numbers: 1 LAND, 2 RTL, 3 SmartRTL or RTL, 4 SmartRTL or LAND, 5 terminate
        (here: LAND, a simulator does not drop vehicles); a mode already bringing the vehicle down is kept."""
        if act <= 0 or self.mode == LAND:
            return
        if act in (3, 4):
            if self.mode == SMART_RTL:
                return
            ok, _ = self.set_mode(SMART_RTL, reason=reason)
            if ok:
                return
        if act in (2, 3) and self.mode != RTL:
            ok, _ = self.set_mode(RTL, reason=reason)
            if ok:
                return
        if act in (2, 3) and self.mode == RTL:
            return
        self.set_mode(LAND, reason=reason)

    def rebuild_fence(self):
        self.fence = Fence.from_items(self.store.items[FENCE], *offset_to_latlon(
            self.origin[0], self.origin[1], self.home_n, self.home_e))
