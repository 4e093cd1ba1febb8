"""flyaq: automatic generation of detailed flight plans from high-level mission descriptions.

A reimplementation of the FLYAQ approach (Di Ruscio, Malavolta, Pelliccione, Tivoli): missions written in the
Monitoring Mission Language (MML) are transformed into one Quadrotor Behaviour Language (QBL) drone behaviour
specification per drone, then into MAVLink scripts.
"""

__version__ = "0.1.0"
