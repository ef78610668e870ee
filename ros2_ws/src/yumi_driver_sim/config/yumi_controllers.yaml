# abb_ros2 controllers for the YuMi (IRB 14000): one joint_trajectory_controller for both
# arms (14 joints, driver_node's controller_joints default) and the joint state
# broadcaster. abb_ros2 (PR #86) ships none; cell.launch.py start_robot:=true passes this
# file to abb_control.launch.py (runtime_config_package:=yumi_driver_sim
# controllers_file:=yumi_controllers.yaml). Same shape as abb_bringup's abb_controllers.yaml.
controller_manager:
  ros__parameters:
    update_rate: 250  # Hz

    joint_state_broadcaster:
      type: joint_state_broadcaster/JointStateBroadcaster

    joint_trajectory_controller:
      type: joint_trajectory_controller/JointTrajectoryController

joint_trajectory_controller:
  ros__parameters:
    joints:
      - robl_joint_1
      - robl_joint_2
      - robl_joint_3
      - robl_joint_4
      - robl_joint_5
      - robl_joint_6
      - robl_joint_7
      - robr_joint_1
      - robr_joint_2
      - robr_joint_3
      - robr_joint_4
      - robr_joint_5
      - robr_joint_6
      - robr_joint_7
    command_interfaces:
      - position
      - velocity
    state_interfaces:
      - position
      - velocity
    state_publish_rate: 100.0
    action_monitor_rate: 20.0
    # driver_node names every joint in every trajectory (the other arm held).
    allow_partial_joints_goal: false
    constraints:
      stopped_velocity_tolerance: 0.0
      goal_time: 0.0
