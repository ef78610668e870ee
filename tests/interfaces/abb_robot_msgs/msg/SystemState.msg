std_msgs/Header header
bool motors_on
bool auto_mode
bool rapid_running
abb_robot_msgs/RAPIDTaskState[] rapid_tasks
abb_robot_msgs/MechanicalUnitState[] mechanical_units
