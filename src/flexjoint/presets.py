"""Presets: the seed paper's plant and scenarios (:func:`paper_plant`, :func:`paper_scenario`) and the robot arms
from example-robot-data's URDFs (:func:`arm`: "panda", "ur5"; docs/serial.md §2)."""

from .config.presets import paper_plant, paper_scenario
from .config.robots import ROBOTS, arm, plant_from_urdf, robot_urdf, serial_arm, size_joint

__all__ = ["ROBOTS", "arm", "paper_plant", "paper_scenario", "plant_from_urdf", "robot_urdf", "serial_arm",
           "size_joint"]
