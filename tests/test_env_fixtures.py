"""Small hand-made maps shared by the env, sensor and gym tests (this file holds no tests)."""

from __future__ import annotations

from tentarl.sim.maps import BoxObstacle, MapSpec, PedestrianGroup, Region


def corridor(*, wall_x: float = 3.0, goal_x: float = -3.0, yaw: float = 0.0, obstacles=(), pedestrians=()) -> MapSpec:
    """A 10 x 4 m walled room; the robot starts at the origin facing +x (``yaw``), a wall block
    whose face is at ``x = wall_x`` stands ahead; the goal is the point ``(goal_x, 0)``."""
    t = 0.5
    walls = (
        BoxObstacle(name="north", center=(0.0, 2.0 + t / 2), size=(12.0, t, 1.0), kind="wall"),
        BoxObstacle(name="south", center=(0.0, -2.0 - t / 2), size=(12.0, t, 1.0), kind="wall"),
        BoxObstacle(name="west", center=(-5.0 - t / 2, 0.0), size=(t, 4.0, 1.0), kind="wall"),
        BoxObstacle(name="east", center=(5.0 + t / 2, 0.0), size=(t, 4.0, 1.0), kind="wall"),
    )
    obs = (BoxObstacle(name="block", center=(wall_x + 0.5, 0.0), size=(1.0, 1.0, 1.0)),) + tuple(obstacles)
    return MapSpec(
        name="corridor",
        walls=walls,
        obstacles=obs,
        start_regions=(Region(x=(0.0, 0.0), y=(0.0, 0.0)),),
        goal_regions=(Region(x=(goal_x, goal_x), y=(0.0, 0.0)),),
        start_yaw=yaw,
        pedestrians=tuple(pedestrians),
        bounds=((-5.0, 5.0), (-2.0, 2.0)),
    )


def standing_pedestrian(x: float, y: float) -> PedestrianGroup:
    """One pedestrian that (almost) stands at ``(x, y)``."""
    return PedestrianGroup(name="p", start=(x, y), waypoints=((x, y),), waypoint_radius=0.5,
                           speed_mean=0.01, speed_std=0.0)


def random_room() -> MapSpec:
    """A 6 x 6 room with random starts/goals in two regions and one box."""
    t = 0.5
    walls = (
        BoxObstacle(name="n", center=(0.0, 3.0 + t / 2), size=(7.0, t, 1.0), kind="wall"),
        BoxObstacle(name="s", center=(0.0, -3.0 - t / 2), size=(7.0, t, 1.0), kind="wall"),
        BoxObstacle(name="w", center=(-3.0 - t / 2, 0.0), size=(t, 6.0, 1.0), kind="wall"),
        BoxObstacle(name="e", center=(3.0 + t / 2, 0.0), size=(t, 6.0, 1.0), kind="wall"),
    )
    return MapSpec(
        name="room6",
        walls=walls,
        obstacles=(BoxObstacle(name="box", center=(0.0, 0.0), size=(0.8, 0.8, 1.0)),),
        start_regions=(Region(x=(-2.5, -1.0), y=(-2.5, 2.5)), Region(x=(1.0, 2.5), y=(-2.5, 2.5))),
        bounds=((-3.0, 3.0), (-3.0, 3.0)),
    )
