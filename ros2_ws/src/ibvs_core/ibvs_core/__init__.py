"""ROS-free core of the stereo IBVS product: errors, input validation, feature and prediction types."""
