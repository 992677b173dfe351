"""Planar rigid-flexible spacecraft deploying solar arrays: model, ROS 2 nodes, offline command."""
__version__ = '0.1.0'
