"""The perception layer's commands: `gen-data`, `train`, `eval-pose`, `estimate`."""
