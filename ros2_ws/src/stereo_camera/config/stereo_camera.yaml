stereo_camera:
  ros__parameters:
    source: topics               # topics (simulator / any driver) | usb | files
    left_calibration: ""         # camera_info YAML; empty with source topics: from camera_info (parallel rig)
    right_calibration: ""
    extrinsics: ""               # R, T of the right camera (stereo_calibrate writes it)
    alpha: 0.0                   # 0: rectified images cropped to valid pixels; 1: all source pixels kept
    files_path: ""               # folder of left*/right* image pairs (source files)
    rate: 30.0                   # Hz, usb and files
    usb_left_device: /dev/video0
    usb_right_device: /dev/video2
    usb_side_by_side: false
    usb_width: 640
    usb_height: 480
    usb_exposure: -1.0           # -1 = auto exposure
