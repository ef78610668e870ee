# The workspace on the robot cell's software stack: Ubuntu 24.04 + apt ROS 2 Jazzy.
#   docker build -f docker/Dockerfile -t push-policies .
#   docker run --rm -it --net=host --shm-size=512m push-policies \
#       ros2 launch yumi_driver_sim sim.launch.py
# Shared memory: our Fast DDS profile for large clouds
# (push_perception/config/fastdds_large_clouds.xml) asks for a 128 MB segment per
# participant, and Docker's /dev/shm is 64 MB by default: without --shm-size (or
# --ipc=host) Fast DDS cannot create that segment.
# apt provides ROS and the common scientific stack; pip (into the system Python, as the
# image has no other) provides what Ubuntu does not package: pybullet, python-fcl,
# rosbags, open3d (benchmarks only).
FROM ros:jazzy-ros-base

SHELL ["/bin/bash", "-c"]
ENV DEBIAN_FRONTEND=noninteractive

RUN apt-get update && apt-get install -y --no-install-recommends \
        python3-pip python3-numpy python3-scipy python3-opencv python3-yaml \
        python3-matplotlib python3-pandas python3-shapely python3-pytest \
        python3-colcon-common-extensions \
        ros-jazzy-rosidl-default-generators ros-jazzy-sensor-msgs \
        ros-jazzy-geometry-msgs ros-jazzy-visualization-msgs ros-jazzy-trajectory-msgs \
        ros-jazzy-std-srvs ros-jazzy-rmw-fastrtps-cpp ros-jazzy-launch-ros \
        ros-jazzy-control-msgs ros-jazzy-diagnostic-msgs \
        libusb-1.0-0 libgl1 libegl1 \
    && rm -rf /var/lib/apt/lists/*

COPY requirements-cell.txt /tmp/requirements-cell.txt
RUN pip3 install --break-system-packages --no-cache-dir -r /tmp/requirements-cell.txt

WORKDIR /ws
COPY ros2_ws/src /ws/src
RUN source /opt/ros/jazzy/setup.bash && colcon build --symlink-install

RUN echo 'source /opt/ros/jazzy/setup.bash && source /ws/install/setup.bash' >> /root/.bashrc
CMD ["bash"]
