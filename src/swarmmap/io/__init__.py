"""File formats: atomic writes, run directories, ROS maps, images, pose logs, the HTML report."""
