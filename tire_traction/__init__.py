"""tire_traction: tractive performance of a drive tyre on deformable soil.

Pure-Python traction model (soil, contact, rolling resistance, traction,
slip, goodness of fit), rosbag2/MCAP I/O, and the ROS 2 estimator, replay and
play entry points. See docs/ARCHITECTURE.md for the module map and contracts.
"""

__version__ = '0.2.0'
