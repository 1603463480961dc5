"""Estimating a frame's objects: the masks trimmed for pose, the `PoseEstimator`, the
geometric baseline, the estimators by name, one entry that perceives a whole frame, and the
evaluation of all of it on rendered frames (`inkl-grasp eval-pose`)."""
