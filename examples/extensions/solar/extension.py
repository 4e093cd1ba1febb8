"""Solar-plant inspection: search panel rows for hotspots with a thermal camera (FLYAQ paper, section 2).

Use it with ``flyaq validate --extension examples/extensions/solar MISSION.xmi``.
"""

from flyaq.extensions import Extension, MavCommand, Report, Search, TaskSpec

extension = Extension("solar", ["solar.ecore"])  # the .ecore is found beside this file

MAV_CMD_IMAGE_START_CAPTURE = 2000  # MAVLink common.xml


@extension.maps_task("PanelInspectionTask")
def panel_inspection(task):
    # search(hotspot, rowSpacing) over the rows at the task's altitude, a thermal image at every waypoint
    return TaskSpec(zone=task.zone, strategy=Search(task.rowSpacing, target=task.hotspot),
                    action=task.action or "ThermalImage", altitude=task.altitude,
                    heading=task.heading if task.eIsSet("heading") else None)


@extension.translates_action("ThermalImage")
def thermal_image(action, phase):
    # IMAGE_START_CAPTURE: param1 camera id, param3 one image; then tell the operator where it was taken
    return [MavCommand("thermal image", MAV_CMD_IMAGE_START_CAPTURE, (action.cameraId, 0, 1, 0, 0, 0, 0)),
            Report(f"thermal image taken (camera {action.cameraId})")]
