"""Crash-safe rosbag2 bags: a writer that loses at most a checkpoint period on kill -9, and the
repair that makes what a killed writer left readable again. No ROS import."""
from railvib_ros.recording.repair import recorded_counts, repair_bag, RepairReport
from railvib_ros.recording.writer import CrashSafeWriter, STORAGES

__all__ = ['CrashSafeWriter', 'recorded_counts', 'repair_bag', 'RepairReport', 'STORAGES']
