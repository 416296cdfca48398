"""The robot model: description (YAML schema), the Pinocchio platform, the robot and its
free/controlled coordinates, loaders for URDF + pulley YAML and Bologna JSON."""

from cdpr_pin.model.loader import embedded_names, embedded_robot, load_robot, thesis_robot
from cdpr_pin.model.robot import Robot

__all__ = ["Robot", "embedded_names", "embedded_robot", "load_robot", "thesis_robot"]
