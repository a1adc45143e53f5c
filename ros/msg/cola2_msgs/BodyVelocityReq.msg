Header header
GoalDescriptor goal
geometry_msgs/Twist twist
Bool6Axis disable_axis
