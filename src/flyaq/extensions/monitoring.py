"""The paper's monitoring extension (section 2): PhotoGridTask, RoadTask, TakePhoto, RecordVideo, VisualTarget."""

from ..camera import survey_of
from ..models.registry import metamodel_path
from . import Extension, MavCommand, Sweep, TaskSpec, stated_strategy

__all__ = ["extension"]

extension = Extension("monitoring", [metamodel_path("extensions/monitoring")])

# MAVLink command ids (common.xml)
MAV_CMD_DO_DIGICAM_CONTROL = 203
MAV_CMD_IMAGE_START_CAPTURE = 2000
MAV_CMD_VIDEO_START_CAPTURE = 2500
MAV_CMD_VIDEO_STOP_CAPTURE = 2501


@extension.maps_task("PhotoGridTask")
def photo_grid(task):
    # PGT: sweep(gridSize) over its polygon at its altitude, a photo at every waypoint (the user may still give
    # an explicit strategy or action, which wins: a stated Search is planned as a search). In the camera's terms
    # (a GSD or an overlap) lanes are the side-overlap spacing apart and photos the front-overlap spacing apart
    # along them, at the altitude the GSD needs.
    survey = survey_of(task)
    if survey is not None:
        return TaskSpec(zone=task.zone, strategy=Sweep(survey.lane_spacing), action=task.action or "TakePhoto",
                        altitude=survey.altitude, heading=_heading(task), photo_spacing=survey.photo_spacing,
                        survey=survey)
    return TaskSpec(zone=task.zone, strategy=stated_strategy(task, "gridSize"), action=task.action or "TakePhoto",
                    altitude=task.altitude, heading=_heading(task))


@extension.maps_task("RoadTask")
def road(task):
    # RT: along the polyline, a photo every photoDistance metres (or the strategy the task states); in the
    # camera's terms at the front-overlap spacing, at the altitude the GSD needs.
    survey = survey_of(task)
    if survey is not None:
        return TaskSpec(zone=task.zone, strategy=Sweep(survey.photo_spacing), action=task.action or "TakePhoto",
                        altitude=survey.altitude, heading=_heading(task), survey=survey)
    return TaskSpec(zone=task.zone, strategy=stated_strategy(task, "photoDistance"),
                    action=task.action or "TakePhoto", altitude=task.altitude, heading=_heading(task))


def _heading(task):
    return task.heading if task.eIsSet("heading") else None


@extension.translates_action("TakePhoto")
def take_photo(action, phase):
    # ArduCopter triggers its camera on DO_DIGICAM_CONTROL (param5 = 1 shoots); MAVLink camera-protocol cameras
    # take IMAGE_START_CAPTURE (param3 = 1 image, param4 = sequence number 0 = none).
    return [
        MavCommand("digicam shoot", MAV_CMD_DO_DIGICAM_CONTROL, (0, 0, 0, 0, 1, 0, 0)),
        MavCommand("image capture", MAV_CMD_IMAGE_START_CAPTURE, (0, 0, 1, 0, 0, 0, 0)),
    ]


@extension.translates_action("RecordVideo")
def record_video(action, phase):
    if phase == "start":
        return [MavCommand("video start", MAV_CMD_VIDEO_START_CAPTURE, (0, 0, 0, 0, 0, 0, 0))]
    if phase == "stop":
        return [MavCommand("video stop", MAV_CMD_VIDEO_STOP_CAPTURE, (0, 0, 0, 0, 0, 0, 0))]
    return []
