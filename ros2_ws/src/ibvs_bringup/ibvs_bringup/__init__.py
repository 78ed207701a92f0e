"""Launcher, profiles and lab tools of the stereo IBVS pipeline."""
