"""Detects the target's features in both rectified images, matches them along epipolar lines and triangulates them."""
