"""Rigid motion between two scans: from correspondences (`motion`: least squares, RANSAC, errors) and from
descriptors alone (`pair`: describe, match, RANSAC, ICP)."""
