"""Stereo / monocular image-based visual servoing of a 4-DOF SCARA (paper Sec. 2-3.2)."""
