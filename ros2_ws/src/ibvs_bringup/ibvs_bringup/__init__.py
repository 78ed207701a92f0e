"""Launcher and launch profiles of the stereo IBVS pipeline."""
