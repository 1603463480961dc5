"""The simulation layer's commands: `render` (and the scene flags that `pick` shares)."""
