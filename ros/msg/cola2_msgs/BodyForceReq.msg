Header header
GoalDescriptor goal
geometry_msgs/Wrench wrench
Bool6Axis disable_axis
