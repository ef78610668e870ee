"""Defaults every package shares (docs/CONVENTIONS.md, "Bin, frames, sensor")."""

#: The cell's (and the simulator's) bin: inner length x, width y, wall height; metres.
DEFAULT_BIN_SIZE = (0.40, 0.30, 0.10)

#: ``sensor_to_bin`` default: the pose of the sensor frame in the bin frame (bin_T_sensor
#: as a pose), camera 0.80 m above the floor centre looking straight down, optical frame
#: (z forward, x right, y down): 180 degrees about x.
DEFAULT_SENSOR_TO_BIN = (0.0, 0.0, 0.80, 1.0, 0.0, 0.0, 0.0)

#: Frame of the segmented scene and of pushes.
DEFAULT_BIN_FRAME = 'bin'

#: frame_id of the clouds of the Photoneo PhoXi ROS 2 driver.
DEFAULT_SENSOR_FRAME = 'phoxi_camera_sensor'
