"""A Cover stage registered from outside the package: the default boustrophedon with its lanes turned a
quarter turn (across a zone instead of along it).

It declares the one option it takes (``lane_angle``: one lane direction for all the parts of a divided task) and
takes the default fix-ups (``post`` not given: :data:`flyaq.geometry.stages.DEFAULT_POST`). Run
``python examples/custom_cover/cross_lanes.py OUT`` to plan the public event with it into OUT, then
``flyaq check OUT``.
"""

import sys
from pathlib import Path

from flyaq.geometry.cover import cover
from flyaq.geometry.minwidth import min_width
from flyaq.geometry.registry import register
from flyaq.geometry.types import PolygonZone, VolumeZone, footprint


@register("cover", "cross-lanes", accepts={"lane_angle"})
def cross_lanes(start, zone, d, *, heading=None, lane_angle=None):
    if lane_angle is None and isinstance(zone, (PolygonZone, VolumeZone)):
        lane_angle = float(min_width(footprint(zone))[1])  # the default's own direction for an undivided zone
    return cover(start, zone, d, heading=heading, lane_angle=None if lane_angle is None else lane_angle + 90.0)


if __name__ == "__main__":
    from flyaq.transform import transform
    from flyaq.workspace import Workspace

    mission = Path(__file__).resolve().parents[1] / "public_event" / "mission.xmi"
    transform(Workspace(), mission, Path(sys.argv[1]), algorithms={"cover": "cross-lanes"})
