"""The INKL-Pose network: its configuration, layers, losses and checkpoints, and what it reads
of one object (`perception.pose.preprocess`)."""
