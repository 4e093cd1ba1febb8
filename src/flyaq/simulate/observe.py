"""What a simulated run observes: vehicle samples into ``telemetry.csv``; the simulator's events, the scripts'
event files and the ground station's mailbox into ``events.csv`` (in time order, through
:class:`flyaq.simulate.ordered.OrderedRows`); the console lines; the live table.

Used as a part of :class:`flyaq.simulate.run._Run`, whose constructor and start-up set the attributes these
methods read.
"""

from __future__ import annotations

import json
import math

from ..escaping import visible_controls
from .records import MODE_NAMES, cell

__all__ = ["Observer", "mavlink"]


def mavlink():
    """pymavlink's ArduPilot dialect (imported on first use: it costs every flyaq command ~50 ms)."""
    from pymavlink.dialects.v20 import ardupilotmega

    return ardupilotmega


class Observer:
    """Sampling, event draining and display of a run."""

    def event(self, t, drone, kind, detail, lat=None, lon=None, alt=None):
        """One row of ``events.csv``, written in time order; failsafes, script exits and faults also on the
        console."""
        # rows wait a moment for older ones still on their way (script event files), then go out in time order
        self.event_rows.add(t, [None, drone, kind, detail, cell(lat, 8), cell(lon, 8), cell(alt, 2)])
        if kind == "failsafe" or detail.startswith("script exited") or detail.startswith("fault"):
            self.say(f"t={t:7.1f}s {drone}: {kind} {detail}")

    def say(self, text):
        """One console line (unless the live table is showing), kept in the run's log lines."""
        if self.console is not None and not self.live_active:
            self.console.print(visible_controls(text), markup=False, highlight=False)
        self.log_lines.append(text)

    def _sample_sim(self):
        """One telemetry row per simulated vehicle, and each drone's state from it."""
        t = self.sim.clock.now
        for d, v in zip(self.drones, self.sim.vehicles):
            s = v.state
            d.mode, d.alt, d.battery, d.armed, d.landed = s.mode, s.alt, s.battery_remaining, s.armed, s.landed
            d.flew = d.flew or not s.landed
            self.telemetry.row([cell(s.time_boot_s, 3), d.name, cell(s.lat, 8), cell(s.lon, 8), cell(s.alt, 2),
                                cell(s.heading, 1), cell(s.groundspeed, 2), s.mode, int(s.armed),
                                s.battery_remaining])
        return t

    def _sample_links(self):
        """One telemetry row per external vehicle from its latest messages, and its photos as events."""
        m = mavlink()
        for d in self.drones:
            link = d.link
            hb, pos, st = link.latest("HEARTBEAT"), link.latest("GLOBAL_POSITION_INT"), link.latest("SYS_STATUS")
            t = self.now(d)
            if hb is not None:
                d.mode = MODE_NAMES.get(hb.custom_mode, str(hb.custom_mode))
                d.armed = bool(hb.base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED)
            if st is not None:
                d.battery = st.battery_remaining
            for p in link.take_photos():
                d.photos += 1
                self.event(t, d.name, "photo", f"image {p.img_idx}", p.lat / 1e7, p.lng / 1e7, p.alt_rel)
            if pos is None:
                continue
            d.alt = pos.relative_alt / 1000.0
            d.landed = d.alt < 0.3 and not d.armed
            d.flew = d.flew or d.alt > 1.0
            hdg = pos.hdg / 100.0 if pos.hdg != 65535 else math.nan
            self.telemetry.row([cell(t, 3), d.name, cell(pos.lat / 1e7, 8), cell(pos.lon / 1e7, 8), cell(d.alt, 2),
                                cell(hdg, 1), cell(math.hypot(pos.vx, pos.vy) / 100.0, 2), d.mode, int(d.armed),
                                "" if st is None else st.battery_remaining])

    def _drain_sim_events(self):
        """The simulator's events (photos, modes, arming, landings, targets, fences, battery failsafes)
        as event rows; battery failsafes and landings below the reserve as problems."""
        by_sysid = {i + 1: d for i, d in enumerate(self.drones)}
        while self.sim_events:
            e = self.sim_events.popleft()
            d = by_sysid.get(e.get("sysid"))
            if d is None:
                continue
            kind, t = e.get("type"), e.get("time")
            pos = (e.get("lat"), e.get("lon"), e.get("alt"))
            if kind == "photo":
                d.photos += 1
                self.event(t, d.name, "photo", f"image {e.get('img_idx')}", *pos)
            elif kind == "video":
                # a camera action at a planned point, as the telemetry checker counts them ("photo" kind)
                self.event(t, d.name, "photo", "video start" if e.get("recording") else "video stop", *pos)
            elif kind == "mode":
                self.event(t, d.name, "state", f"vehicle mode {e.get('mode')} (was {e.get('previous')})")
            elif kind == "arm":
                self.event(t, d.name, "state", "vehicle armed" if e.get("armed") else
                           f"vehicle disarmed ({e.get('reason', '')})")
            elif kind == "landed":
                left = e.get("remaining")
                self.event(t, d.name, "state", "vehicle landed" if left is None else
                           f"vehicle landed with {100 * left:.1f} % of its battery", *pos)
                self._check_reserve(d, t, left)
            elif kind == "found":
                self.event(t, d.name, "state", f"camera found target {e.get('target')}", *pos)
            elif kind == "fence":
                self.event(t, d.name, "failsafe", f"fence breach {e.get('breach')}: {e.get('action')}", *pos)
            elif kind == "crash":
                what = f"crashed into the ground ({e.get('ground')} m AMSL)"
                self.event(t, d.name, "failsafe", what, *pos)
                self.problems.append(f"{d.name}: {what} at t={t:.1f} s")
            elif kind == "battery_failsafe":
                stage, left = e.get("stage", "low"), e.get("remaining")
                what = f"battery failsafe ({stage}, {100 * left:.1f} % left)" if left is not None else \
                    "battery failsafe"
                self.event(t, d.name, "failsafe", what, *pos)
                self.problems.append(f"{d.name}: {what} at t={t:.1f} s")

    def _check_reserve(self, d, t, left):
        """A landing below the drone model's reserve is a violation (the plan promised at least the reserve)."""
        model = self.models.get(d.name)
        if left is None or model is None or left >= model["reserve"]:
            return
        self.problems.append(f"{d.name}: landed at t={t:.1f} s with {100 * left:.1f} % of its battery, below its "
                             f"reserve of {100 * model['reserve']:.0f} %")

    def _drain_script_events(self):
        """The complete lines the scripts appended to their event files since the last call."""
        for d in self.drones:
            p = d.events_path
            try:
                with open(p, "rb") as fh:
                    fh.seek(d.events_pos)
                    data = fh.read()
            except OSError:
                continue
            end = data.rfind(b"\n")
            if end < 0:
                continue
            d.events_pos += end + 1
            for line in data[:end].split(b"\n"):
                try:
                    rec = json.loads(line)
                except ValueError:
                    continue
                t = rec.get("time")
                if t is None:
                    t = self.now(d)
                kind, detail = str(rec.get("kind", "")), str(rec.get("detail", ""))
                if kind == "state" and not detail.startswith(("FAILSAFE", "mission complete")):
                    d.state = detail
                self.event(t, rec.get("drone", d.name), kind, detail, rec.get("latitude"), rec.get("longitude"),
                           rec.get("altitude"))

    def _drain_ground(self):
        """The messages the ground station received since the last call; a failsafe report loses its drone."""
        hist = self.gs.mailbox.messages()
        for m in hist[self.gs_seen:]:
            self.event(self.now(), "ground", "received", f"{m['kind']} {m['name']} from {m['from']}")
            data = m.get("data") or {}
            d = self.by_id.get(m["from"])
            if m["kind"] == "report" and data.get("failsafe") and d is not None:
                # its failsafe fired: it abandons the mission and will send no more done messages
                self._lose(d, f"failsafe {data.get('failsafe')}")
        self.gs_seen = len(hist)

    def table(self, t):
        """The live table: one row per drone."""
        from rich.table import Table

        from ..escaping import terminal_text

        tab = Table(title=f"flyaq simulate {self.dir.name}: t = {t:,.1f} s (vehicle clock)", expand=False)
        for col in ("drone", "script", "mode", "alt (m)", "state / task", "photos", "battery"):
            tab.add_column(col, justify="right" if col in ("alt (m)", "photos", "battery") else "left",
                           overflow="ellipsis", no_wrap=True, max_width=40 if col == "state / task" else None)
        for d in self.drones:
            # names and states come from the mission (and through the scripts' reports): text, never markup
            tab.add_row(terminal_text(d.name), terminal_text(d.status), terminal_text(d.mode), f"{d.alt:.1f}",
                        terminal_text(d.state), str(d.photos),
                        "-" if not math.isfinite(d.battery) else f"{d.battery:.0f}%")
        return tab
