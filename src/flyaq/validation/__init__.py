"""The rules of ``flyaq validate``, one module per family; :mod:`flyaq.validate` lists them in the order they run.

:mod:`.facts` (the mission under validation and what rules share), :mod:`.common` (number and name formatting),
:mod:`.structure` (the metamodel's multiplicities and types), :mod:`.names`, :mod:`.geometry` (coordinates and
shapes), :mod:`.numbers` (safety and drone-model numbers), :mod:`.graph` (the task dependency graph),
:mod:`.blockers` (the no-fly zones and obstacles near a shape), :mod:`.tasks`, :mod:`.homes`.

A rule is a function ``rule(v)`` of a :class:`.facts.MissionFacts` ``v`` that appends its problems to
``v.problems``, one line naming the element.
"""

__all__ = []
