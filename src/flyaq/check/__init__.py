"""flyaq.check: an independent checker of generated plans (``flyaq check DIR``) and of flown telemetry.

>>> from flyaq.check import check_plan, format_violation, run_check   # doctest: +SKIP
"""

from .checker import CheckResult, analyse, check_plan, run_check
from .violations import Violation, format_violation

__all__ = ["Violation", "format_violation", "check_plan", "run_check", "analyse", "CheckResult"]
