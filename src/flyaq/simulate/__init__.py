"""flyaq.simulate: prove a plan by flying it in simulation (FLYAQ paper, section 5).

``flyaq simulate DIR`` flies a ``flyaq transform`` output folder: one simulated ArduCopter per drone
(:mod:`flyaq.sitl`, or external MAVLink vehicles such as ArduPilot SITL), the generated runtime's ground station, and
every drone's generated script as its own process; it records ``telemetry.csv`` and ``events.csv`` for
``flyaq check DIR --telemetry``. ``flyaq demo`` transforms, flies and checks the bundled public-event mission.

Example::

    from flyaq.simulate import simulate
    result = simulate("public_event-plan", speedup=20)
    assert result.code == 0

Scenario files (track messages, targets, faults): :mod:`flyaq.simulate.scenario`.
"""

__all__ = ["simulate", "SimulationResult", "Scenario", "load_scenario", "parse_scenario"]

_HOME = {"simulate": "run", "SimulationResult": "run", "Scenario": "scenario", "load_scenario": "scenario",
         "parse_scenario": "scenario"}


def __getattr__(name):
    # imported on first use (PEP 562): every ``flyaq`` command registers ``simulate`` through this package, and
    # the runner's import of pymavlink's ArduPilot dialect would cost each of them ~50 ms at start-up
    if name in _HOME:
        from importlib import import_module

        value = getattr(import_module(f"{__name__}.{_HOME[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
