"""Real-time factor and CPU use of flyaq.sitl: N vehicles (1, 10, 50) at speed-up 20, a pymavlink client per vehicle.

Run: ``python benchmarks/sitl.py [--seconds S] [--n 1,10,50] [--speedup K]``. The simulator runs in this process;
the clients (one pymavlink TCP connection per vehicle, parsing every message, and flying it: GUIDED, arm, take-off
to 20 m, then a guided go-to 2 km away so every vehicle is in the air during the measurement) run in one child
process, so the two CPU figures are separate. CPU is in percent of one core (2 cores = 200 %).

``--terrain`` puts every vehicle over a synthetic elevation model (one ground look-up per physics step).

Target: with 50 vehicles at speed-up 20 the simulator keeps the requested speed-up (real-time factor >= 19) on two
cores while its clients run.
"""

from __future__ import annotations

import argparse
import json
import resource
import selectors
import subprocess
import sys
import time

__all__ = ["main", "run_case"]


def _client(endpoints, seconds):
    """Child process: connect, fly every vehicle, read everything; print one JSON line with counts."""
    from pymavlink import mavutil
    mav = mavutil.mavlink
    links = [mavutil.mavlink_connection(ep, source_system=255, autoreconnect=False) for ep in endpoints]
    sel = selectors.DefaultSelector()
    for i, m in enumerate(links):
        sel.register(m.port, selectors.EVENT_READ, i)
    phase = [0] * len(links)  # 0 wait EKF, 1 guided+arm sent, 2 takeoff sent, 3 goto sent
    last = [0.0] * len(links)
    msgs = 0
    flying = set()
    start = time.monotonic()
    measure_from = None
    measured = 0
    while time.monotonic() - start < seconds + 60:
        for key, _ in sel.select(0.05):
            i = key.data
            m = links[i]
            while True:
                msg = m.recv_msg()
                if msg is None:
                    break
                msgs += 1
                if measure_from is not None:
                    measured += 1
                t = msg.get_type()
                now = time.monotonic()
                if phase[i] == 0 and t == "EKF_STATUS_REPORT" and msg.flags & mav.EKF_PRED_POS_HORIZ_ABS:
                    m.set_mode_apm(4)
                    m.arducopter_arm()
                    phase[i], last[i] = 1, now
                elif phase[i] == 1 and t == "HEARTBEAT" and msg.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED:
                    m.mav.command_long_send(m.target_system, 1, mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 0, 20)
                    phase[i], last[i] = 2, now
                elif phase[i] == 1 and now - last[i] > 1.0:
                    m.set_mode_apm(4)
                    m.arducopter_arm()
                    last[i] = now
                elif phase[i] == 2 and t == "GLOBAL_POSITION_INT" and msg.relative_alt > 15000:
                    m.mav.mission_item_send(m.target_system, 1, 0, 3, 16, 2, 0, 0, 0, 0, 0,
                                            msg.lat * 1e-7 + 0.018, msg.lon * 1e-7, 20)
                    phase[i] = 3
                elif phase[i] == 3 and t == "VFR_HUD" and msg.groundspeed > 1.0:
                    flying.add(i)
        if measure_from is None and len(flying) == len(links):
            measure_from = time.monotonic()
            print(json.dumps({"ready": True}), flush=True)
        if measure_from is not None and time.monotonic() - measure_from >= seconds:
            break
    wall = time.monotonic() - measure_from if measure_from else 0.0
    print(json.dumps({"msgs": msgs, "measured": measured, "wall": wall, "flying": len(flying)}), flush=True)
    for m in links:
        m.close()


def _rolling_ground():
    """A synthetic 1 arc-second tile under the benchmark's homes (ArduPilot SITL's CMAC): 584 m with 5 m rolls
    every ~300 m, low enough that the flights at 20 m never touch it, so every step pays the ground look-up."""
    import numpy as np

    from flyaq.terrain import ElevationModel

    k = np.arange(3601) * 2.0 * np.pi / 10.0
    heights = 584.0 + 5.0 * np.sin(k)[:, None] * np.cos(k)[None, :]
    return ElevationModel(heights, 149.0, -36.0, 150.0, -35.0, "rolling")


def run_case(n, speedup, seconds, terrain=False):
    from flyaq.sitl import Simulator
    sim = Simulator(n, speedup=speedup, port_base=0)
    if terrain:  # every vehicle over an elevation model (flyaq.sitl.terrain): a ground look-up per physics step
        ground = _rolling_ground()
        for v in sim.vehicles:
            v.use_terrain(ground)
    sim.start()
    proc = subprocess.Popen([sys.executable, __file__, "--client", "--seconds", str(seconds), *sim.endpoints],
                            stdout=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()  # 'ready': every vehicle is flying
        if not line:
            raise RuntimeError("client died before all vehicles flew")
        t0, c0, v0 = time.monotonic(), time.process_time(), sim.clock.now
        lag0 = sim.clock.lagged_steps
        result = json.loads(proc.stdout.readline())
        wall = time.monotonic() - t0
        cpu = time.process_time() - c0
        vehicle_s = sim.clock.now - v0
        proc.wait(timeout=30)
        child = resource.getrusage(resource.RUSAGE_CHILDREN)
        child_cpu = child.ru_utime + child.ru_stime
        states = [v.state for v in sim.vehicles]
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        sim.stop()
    return {"n": n, "speedup": speedup, "rtf": vehicle_s / wall, "sim_cpu_pct": 100.0 * cpu / wall,
            "client_cpu_pct_total": child_cpu, "msgs_per_s": result["measured"] / max(result["wall"], 1e-9),
            "airborne": sum(1 for s in states if not s.landed), "lagged_steps": sim.clock.lagged_steps - lag0,
            "wall_s": wall}


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--client", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--seconds", type=float, default=8.0)
    ap.add_argument("--n", default="1,10,50")
    ap.add_argument("--speedup", type=float, default=20.0)
    ap.add_argument("--terrain", action="store_true", help="vehicles over a synthetic elevation model")
    ap.add_argument("endpoints", nargs="*")
    args = ap.parse_args(argv)
    if args.client:
        _client(args.endpoints, args.seconds)
        return []
    rows = []
    prev_child = 0.0
    for n in [int(x) for x in args.n.split(",")]:
        r = run_case(n, args.speedup, args.seconds, args.terrain)
        # RUSAGE_CHILDREN accumulates over the children reaped so far: take the difference per case
        total = r["client_cpu_pct_total"]
        r["client_cpu_s"] = total - prev_child
        prev_child = total
        del r["client_cpu_pct_total"]
        rows.append(r)
    print(f"{'vehicles':>8} | {'speedup':>7} | {'achieved RTF':>12} | {'sim CPU %':>9} | {'client CPU s':>12} | "
          f"{'msgs/s to clients':>17} | {'airborne':>8} | target")
    print("-" * 110)
    for r in rows:
        target = "RTF >= 0.95 x speedup" if r["n"] == 50 else ""
        print(f"{r['n']:>8} | {r['speedup']:>7g} | {r['rtf']:>12.2f} | {r['sim_cpu_pct']:>9.0f} | "
              f"{r['client_cpu_s']:>12.1f} | {r['msgs_per_s']:>17.0f} | {r['airborne']:>8} | {target}")
    return rows


if __name__ == "__main__":
    main()
