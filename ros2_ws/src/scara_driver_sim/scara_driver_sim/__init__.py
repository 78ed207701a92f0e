"""SCARA driver node: PyBullet simulator backend (robot, stereo cameras, moving parts, sim clock) or serial bridge to hardware."""
