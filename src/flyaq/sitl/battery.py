"""The battery of a simulated ArduCopter: the drain of the drone model's power model, the voltage a client
reads (resting voltage less the sag under load), the charge left, and MAV_CMD_BATTERY_RESET.

A mixin of :class:`flyaq.sitl.vehicle.Vehicle`, kept apart because the pack is the vehicle's energy account: the
planner's energy estimate is checked against it, so its formulas stand alone and visible here (the simulator is
the independent side of that estimate). It reads ``self.armed``, ``self.body``, ``self.params``, ``wind()`` and
keeps ``consumed_mah`` and ``current``; the battery failsafe that acts on it is in :mod:`flyaq.sitl.failsafe`.

Example::

    v.remaining_fraction()      # 0..1, what the reserve check at landing compares
    v.voltage()                 # V under the present current
"""

import math

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from ..vehicledata import HOVER_CURRENT_A

__all__ = ["Battery", "HOVER_CURRENT", "IDLE_CURRENT", "ARMED_GROUND_CURRENT", "CELLS", "INTERNAL_RESISTANCE"]

M = mavlink
HOVER_CURRENT = HOVER_CURRENT_A  # A for a ~1.5 kg quad on 3S (the pack of a drone model is sized from it)
IDLE_CURRENT = 0.4
ARMED_GROUND_CURRENT = 2.0
CELLS = 3
INTERNAL_RESISTANCE = 0.02  # ohm


class Battery:
    """Charge, current and voltage of one vehicle's pack."""

    def _battery(self, dt):
        """Drain by the drone model's power model (see :meth:`power_ratio`): the pack holds ``BATT_CAPACITY`` mAh
        and hovering draws ``HOVER_CURRENT``, so its endurance at hover is ``BATT_CAPACITY * 3.6 / HOVER_CURRENT``
        seconds. A disarmed vehicle's electronics draw ``IDLE_CURRENT``, which the power model leaves out (the
        motors are what the plan pays for), so it is reported but not drained."""
        ratio = self.power_ratio()
        if ratio is None:
            self.current = IDLE_CURRENT
            return
        self.current = HOVER_CURRENT * ratio
        self.consumed_mah += self.current * dt / 3.6

    def power_ratio(self):
        """Power / hover power now, or None when disarmed: 1 on the ground armed, hovering, climbing or
        descending; ``1 + (SIM_BATT_CRUISE_PF - 1) * min(1, v / SIM_BATT_CRUISE_SPD)`` in forward flight at
        horizontal air speed v (the formula of flyaq.flight, written again here on purpose: the simulator is the
        independent side of the estimate)."""
        if not self.armed:
            return None
        b = self.body
        if b.on_ground:
            return 1.0
        wn, we = self.wind()
        v = math.hypot(b.vn - wn, b.ve - we)
        cruise = max(self.params["SIM_BATT_CRUISE_SPD"], 0.1)
        return 1.0 + (self.params["SIM_BATT_CRUISE_PF"] - 1.0) * min(1.0, v / cruise)

    def reset_battery(self, percent) -> bool:
        """MAV_CMD_BATTERY_RESET: the pack now holds ``percent`` of its capacity (a pack swapped by the ground
        crew; ArduPilot's monitor takes the same command). Refused while armed: packs are swapped on the ground,
        motors off. A new pack clears the battery failsafe's stage."""
        if self.armed or not 0.0 <= float(percent) <= 100.0:
            return False
        self.consumed_mah = self.capacity() * (1.0 - float(percent) / 100.0)
        self.battery_failsafe = None
        self.emit("battery_reset", remaining=round(self.remaining_fraction(), 4))
        return True

    def capacity(self):
        return max(self.params["BATT_CAPACITY"], 1.0)

    def remaining_fraction(self):
        """The charge left, 0..1 (unrounded: the reserve check at landing compares this)."""
        return max(0.0, 1.0 - self.consumed_mah / self.capacity())

    def battery_remaining_pct(self):
        return max(0, min(100, int(round(100.0 * self.remaining_fraction()))))

    def resting_voltage(self):
        """Open-circuit voltage: linear from SIM_BATT_VOLTAGE (full) to 3.3 V per cell (empty)."""
        full = self.params["SIM_BATT_VOLTAGE"]
        empty = full * 3.3 / 4.2
        return empty + (full - empty) * self.remaining_fraction()

    def voltage(self):
        """Voltage under load: the resting voltage less the sag of the current through the cells' resistance."""
        return self.resting_voltage() - self.current * INTERNAL_RESISTANCE * CELLS

    def time_remaining_s(self):
        """Seconds of charge left at the present draw (BATTERY_STATUS.time_remaining; 0 = unknown)."""
        if self.current <= IDLE_CURRENT:
            return 0
        return int(max(0.0, self.capacity() - self.consumed_mah) * 3.6 / self.current)

    def charge_state(self):
        return {None: M.MAV_BATTERY_CHARGE_STATE_OK, "low": M.MAV_BATTERY_CHARGE_STATE_LOW,
                "critical": M.MAV_BATTERY_CHARGE_STATE_CRITICAL}[self.battery_failsafe or None]
