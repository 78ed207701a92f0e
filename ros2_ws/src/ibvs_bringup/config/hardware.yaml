description: real SCARA over the serial bridge and two USB cameras (calibration in ./calib, set-point taught)
use_sim_time: false
nodes:
  - {name: ibvs_controller, package: ibvs_controller, executable: ibvs_controller_node, stop_rank: 0,
     parameters: ['ibvs_controller:config/ibvs_controller.yaml'], arguments: ['-p', 'driver_delay_s:=0.05']}
  - {name: scara_driver, package: scara_driver_sim, executable: scara_driver_node, stop_rank: 1,
     parameters: ['scara_driver_sim:config/scara_driver.yaml'], arguments: ['-p', 'backend:=serial']}
  - {name: stereo_camera, package: stereo_camera, executable: stereo_camera_node,
     parameters: ['stereo_camera:config/stereo_camera.yaml'],
     arguments: ['-p', 'source:=usb', '-p', 'left_calibration:=calib/left.yaml',
                 '-p', 'right_calibration:=calib/right.yaml', '-p', 'extrinsics:=calib/extrinsics.yaml']}
  - {name: feature_tracker, package: feature_tracker, executable: feature_tracker_node,
     parameters: ['feature_tracker:config/feature_tracker.yaml']}
  - {name: target_predictor, package: target_predictor, executable: target_predictor_node,
     parameters: ['target_predictor:config/target_predictor.yaml']}
