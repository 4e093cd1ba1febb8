"""ArduCopter-like parameter table of a simulated vehicle.

A small but realistic subset of ArduCopter's parameters, with ArduCopter's names, units and defaults. The simulation
reads them on every step, so a client's PARAM_SET changes behaviour at once (e.g. ``WPNAV_SPEED`` in cm/s, ``RTL_ALT``
in cm, ``LAND_SPEED`` in cm/s, ``DISARM_DELAY`` in s). ``SIM_*`` are simulator settings as in ArduPilot's SITL;
``CAM1_HFOV`` (deg) sets the camera footprint used to find search targets.

Example::

    p = ParamTable(sysid=3)
    p["WPNAV_SPEED"]            # 1000.0 (cm/s)
    p.set("RTL_ALT", 3000)      # -> (index, value, type)
"""

from pymavlink.dialects.v20 import ardupilotmega as mavlink

__all__ = ["ParamTable", "DEFAULTS"]

_I8 = mavlink.MAV_PARAM_TYPE_INT8
_I16 = mavlink.MAV_PARAM_TYPE_INT16
_I32 = mavlink.MAV_PARAM_TYPE_INT32
_F = mavlink.MAV_PARAM_TYPE_REAL32

# (name, default, MAV_PARAM_TYPE). Order is the PARAM_REQUEST_LIST order (ArduPilot sends them sorted by its own
# table order; clients only rely on param_index being stable).
DEFAULTS = (
    ("FORMAT_VERSION", 120, _I16),
    ("SYSID_THISMAV", 1, _I16),
    ("SYSID_MYGCS", 255, _I16),
    ("FRAME_CLASS", 1, _I8),  # quad
    ("FRAME_TYPE", 1, _I8),  # X
    ("ARMING_CHECK", 1, _I32),
    ("DISARM_DELAY", 10, _I8),
    ("ANGLE_MAX", 3000, _I16),  # cdeg
    ("ATC_SLEW_YAW", 6000, _F),  # cdeg/s: yaw rate in auto modes
    ("PILOT_SPEED_UP", 250, _I16),
    ("PILOT_TKOFF_ALT", 0, _F),
    ("WPNAV_SPEED", 1000, _F),  # cm/s
    ("WPNAV_SPEED_UP", 250, _F),
    ("WPNAV_SPEED_DN", 150, _F),
    ("WPNAV_ACCEL", 250, _F),  # cm/s/s
    ("WPNAV_ACCEL_Z", 100, _F),
    ("WPNAV_RADIUS", 200, _F),  # cm
    ("WP_YAW_BEHAVIOR", 2, _I8),  # 0 never change, 1 face next wp, 2 face next wp except RTL, 3 along track
    ("RTL_ALT", 1500, _I16),  # cm
    ("RTL_ALT_FINAL", 0, _I16),
    ("RTL_SPEED", 0, _I16),  # cm/s, 0 = WPNAV_SPEED
    ("RTL_LOIT_TIME", 5000, _I32),  # ms
    ("SRTL_ACCURACY", 2, _F),  # m: SmartRTL breadcrumb spacing and loop-pruning distance
    ("SRTL_POINTS", 300, _I16),  # SmartRTL breadcrumbs kept (ArduPilot: at most 500)
    ("FS_GCS_ENABLE", 0, _I8),  # 0 off, 1 RTL, 3 SmartRTL or RTL, 4 SmartRTL or LAND, 5 LAND
    ("FS_GCS_TIMEOUT", 5, _F),  # s without a heartbeat of SYSID_MYGCS before the GCS failsafe
    ("LAND_SPEED", 50, _I16),  # cm/s below LAND_ALT_LOW
    ("LAND_SPEED_HIGH", 0, _I16),  # cm/s above it, 0 = WPNAV_SPEED_DN
    ("LAND_ALT_LOW", 1000, _I16),  # cm
    ("FENCE_ENABLE", 0, _I8),
    ("FENCE_TYPE", 7, _I8),  # bit 0 max alt, bit 1 circle, bit 2 polygons, bit 3 min alt
    ("FENCE_ACTION", 1, _I8),  # 0 report, 1 RTL, 2 LAND, 3 SmartRTL->RTL, 4 brake, 5 SmartRTL->LAND
    ("FENCE_ALT_MAX", 100, _F),  # m
    ("FENCE_ALT_MIN", -10, _F),
    ("FENCE_RADIUS", 300, _F),  # m
    ("FENCE_MARGIN", 2, _F),
    ("FENCE_TOTAL", 0, _I8),
    ("RALLY_TOTAL", 0, _I8),
    ("MIS_TOTAL", 0, _I16),
    ("BATT_MONITOR", 4, _I8),
    ("BATT_CAPACITY", 5000, _I32),  # mAh
    ("BATT_LOW_VOLT", 10.5, _F),  # V, 0 = not used
    ("BATT_CRT_VOLT", 0, _F),  # V, 0 = not used
    ("BATT_LOW_MAH", 0, _F),  # mAh remaining, 0 = not used
    ("BATT_CRT_MAH", 0, _F),
    # 0 none, 1 LAND, 2 RTL, 3 SmartRTL or RTL, 4 SmartRTL or LAND, 5 terminate (the simulator lands instead)
    ("BATT_FS_LOW_ACT", 0, _I8),
    ("BATT_FS_CRT_ACT", 0, _I8),
    ("CAM1_TYPE", 1, _I8),
    ("CAM1_HFOV", 60, _F),  # deg: footprint radius = alt * tan(HFOV/2)
    ("EK3_ENABLE", 1, _I8),
    ("AHRS_EKF_TYPE", 3, _I8),
    ("GPS_TYPE", 1, _I8),
    ("SR0_POSITION", 4, _I16),
    ("SR0_EXT_STAT", 4, _I16),
    ("SR0_EXTRA1", 4, _I16),
    ("SR0_EXTRA2", 4, _I16),
    ("SR0_EXTRA3", 2, _I16),
    ("SIM_SPEEDUP", 1, _F),
    ("SIM_WIND_SPD", 0, _F),  # m/s
    ("SIM_WIND_DIR", 180, _F),  # deg, direction the wind comes from
    ("SIM_GPS_NOISE", 0, _F),  # m, standard deviation of reported horizontal position
    ("SIM_GPS_NUMSATS", 10, _I8),
    ("SIM_BATT_VOLTAGE", 12.6, _F),  # full 3S pack
    ("SIM_BATT_CAP_AH", 0, _F),
    # the power model of the drone model (flyaq.flight): power / hover power = 1 on the ground armed, hovering or
    # climbing, 1 + (SIM_BATT_CRUISE_PF - 1) * min(1, v / SIM_BATT_CRUISE_SPD) at horizontal speed v
    ("SIM_BATT_CRUISE_PF", 1, _F),
    ("SIM_BATT_CRUISE_SPD", 5, _F),  # m/s: the drone model's cruise speed
)

_INT_TYPES = (_I8, _I16, _I32)


class ParamTable:
    """Named, indexed parameters; item access returns floats (as MAVLink carries them)."""

    def __init__(self, sysid=1, overrides=None):
        self.names = [n for n, _, _ in DEFAULTS]
        self.types = [t for _, _, t in DEFAULTS]
        self.index = {n: i for i, n in enumerate(self.names)}
        self.values = {n: float(v) for n, v, _ in DEFAULTS}
        self.values["SYSID_THISMAV"] = float(sysid)
        self.version = 0  # bumped by every set, so users can cache values derived from parameters
        for name, value in (overrides or {}).items():
            if name not in self.index:
                raise KeyError(f"unknown parameter {name}")
            self.values[name] = float(value)

    def __len__(self):
        return len(self.names)

    def __getitem__(self, name):
        return self.values[name]

    def __contains__(self, name):
        return name in self.values

    def entry(self, index):
        """(name, value, type) of the parameter at ``index``."""
        name = self.names[index]
        return name, self.values[name], self.types[index]

    def set(self, name, value):
        """Set ``name``; integer parameters are rounded as ArduPilot stores them. Returns (index, value, type)."""
        i = self.index[name]
        v = float(value)
        if self.types[i] in _INT_TYPES:
            v = float(round(v))
        self.values[name] = v
        self.version += 1
        return i, v, self.types[i]
