"""flyaq.generate: QBL behaviour models to one runnable MAVLink script per drone (the paper's Acceleo step).

>>> from flyaq.generate import generate_dir     # doctest: +SKIP
>>> generate_dir('build/m1')                    # build/m1/mission.qbl.xmi -> build/m1/scripts/*.py, swarm.json
"""

from .naming import comment_label, safe_name
from .render import FLAVORS, generate, generate_dir, make_environment, py_literal, render_script, runtime_source
from .viewmodel import build, compile_guard

__all__ = ["generate", "generate_dir", "build", "compile_guard", "safe_name", "comment_label", "FLAVORS",
           "make_environment", "py_literal", "render_script", "runtime_source"]
