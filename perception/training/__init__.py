"""Training the pose network: rendered samples in resumable shards, what a step is fed, the
resumable loop, and the recipes that name a shipped checkpoint's whole training."""
