"""Data side of the zoo: scan sources, ground-truth tracks, surface patches, pairs and the DataModule."""
