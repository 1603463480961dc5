"""One generator per NOCS category (`scenes.registry` lists them)."""
