"""The instance detector (RGB-D in, masks, categories and scores out), its crop classifier,
their training frames and their training."""
