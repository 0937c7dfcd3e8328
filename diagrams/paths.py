"""A scenario's desired path as a Drake trajectory source."""

from __future__ import annotations

from freeswing.diagrams.scenario import CirclePath, LinePath, WaypointsPath
from freeswing.systems.arguments import check_arguments
from freeswing.systems.dynamics import FreeswingError
from freeswing.systems.trajectories import (
    CartesianPathSource,
    CircleSource,
    StraightLineSource,
    WaypointsSource,
)

PATH_KINDS = {LinePath: "line", CirclePath: "circle", WaypointsPath: "waypoints"}


def make_source(path: LinePath | CirclePath | WaypointsPath) -> CartesianPathSource:
    """The Drake source of a scenario's path (a new system each call)."""
    rotations = {}
    if getattr(path, "orientation", None) is not None:
        rotations["R_start"], rotations["R_end"] = path.orientation.rotations()
    if isinstance(path, LinePath):
        return StraightLineSource(start=path.start, end=path.end, t_final=path.t_final, **rotations)
    if isinstance(path, CirclePath):
        return CircleSource(
            center=path.center,
            radius=path.radius,
            t_final=path.t_final,
            theta_start=path.start_angle,
            theta_end=path.start_angle + path.sweep,
            normal=path.normal if len(path.center) == 3 else None,
            **rotations,
        )
    if isinstance(path, WaypointsPath):
        return WaypointsSource(points=path.points, t_final=path.t_final, **rotations)
    raise FreeswingError(f"unknown path type {type(path).__name__}")


check_arguments(globals())
