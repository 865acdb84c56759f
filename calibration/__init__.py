"""The calibration tool (camera intrinsics, extrinsics, marker-to-hand): not built yet."""
