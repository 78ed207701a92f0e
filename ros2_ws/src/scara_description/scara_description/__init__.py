"""Shared models of the product: SCARA geometry and kinematics, the pinhole camera and the stereo rig.

Pure numpy; nothing here imports rclpy, so every package (and its unit tests) can use it directly.
"""
