"""Bags: rosbag2-compatible MCAP recording and reading (plain Python, no rclpy).

A small storage-plugin interface like rosbag2's (storage.py) with the MCAP backend (mcap_writer.py,
mcap_reader.py); msgdefs.py gives the ros2msg schema text; report.py, identify.py and
test_sequence.py work on what the reader yields.
"""
from kite_control.bag.storage import BagError, BagMessage, TopicInfo

__all__ = ['BagError', 'BagMessage', 'TopicInfo']
