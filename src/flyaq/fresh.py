"""Compatibility shim: fresh-element construction lives in :mod:`flyaq.models` (``elements``, ``makers``,
``gcpause``).

This module only re-exports the names code has imported from ``flyaq.fresh``, so that importers keep working; new
code imports from :mod:`flyaq.models.elements`, :mod:`flyaq.models.makers` or :mod:`flyaq.models.gcpause`.
Nothing is defined here.
"""

from __future__ import annotations

from .models.elements import (FeaturePlan, FreshValue, class_table, extend_fresh, is_fresh, new_element, plan_for,
                              set_fresh, value_of)
from .models.gcpause import paused_gc
from .models.makers import create_fresh, create_generic, maker_for, maker_source

__all__ = ["new_element", "create_fresh", "create_generic", "maker_for", "maker_source", "value_of", "FeaturePlan",
           "FreshValue", "class_table", "plan_for", "set_fresh", "extend_fresh", "is_fresh", "paused_gc"]
