"""How estimates and masks are scored: the NOCS accuracies and mAP, and mask AP."""
