"""Conversions between run folders and other formats: DRIVE CSV, ROS bags, MCAP."""
