feature_tracker:
  ros__parameters:
    target_model: aruco          # aruco | round_part | blob
    input_images: raw            # raw: detect on image_raw, rectify the feature points | rectified: on image_rect
    aruco_dictionary: DICT_4X4_50
    aruco_id: 0                  # the part's marker
    track: part                  # part | fixture (the controller switches it to place)
    fixture_dictionary: DICT_4X4_50
    fixture_marker_id: 1         # the marker beside the fixture
    ring_holes: 4                # round_part
    blob_hsv_low: [0, 120, 70]   # blob (OpenCV HSV, hue 0-180)
    blob_hsv_high: [10, 255, 255]
    wavelet_denoise: false       # the paper's 2D DWT denoising: no accuracy gain measured in the simulator
    sharpen: 0.0                 # unsharp-mask amount: no accuracy gain measured
    row_tolerance: 1.5           # px, epipolar constraint of the rectified pair
    min_depth: 0.05              # m
    max_depth: 1.0               # m
    publish_debug_image: true
    roi_search: true             # search a window around the last features (whole image when one is lost)
    roi_margin_px: 24.0          # smallest margin of that window (px)
    roi_margin_fraction: 0.5     # margin as a fraction of the features' extent
    roi_full_search_every: 0     # frames between whole-image searches anyway (0: only when lost)
