"""The grasping layer's commands: `pick` and `view`."""
