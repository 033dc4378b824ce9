"""Helpers the ROS readers share (ROS 1 bags, ROS 2 bags, MCAP files with ROS channels): message
type names and field paths, the [ros]/[mcap] config table, header stamps, the rosbags typestore,
choosing topics, and the compiled bulk decoder of fixed-layout messages (cdr_fast)."""
