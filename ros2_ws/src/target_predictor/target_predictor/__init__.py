"""Estimates and predicts the target's motion in image space (none, KF, EKF, RLS)."""
