"""The calibration tool: camera intrinsics (ChArUco), camera pose in the body frame, marker-to-hand transform,
and the validated calibration file read by the stamp task and the estimation mode. Procedures work on images and
poses handed to them and know no scene; the simulated calibration run (`stamp-calibrate`) lives in
`stamp_task.sim_calibration`."""
