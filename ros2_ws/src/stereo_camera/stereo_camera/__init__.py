"""Stereo camera source (simulator topics, USB, files), stereo calibration and rectification."""
