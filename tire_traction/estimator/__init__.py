"""The estimator: a ROS-free core (:mod:`.core`), the rclpy node around it (:mod:`.node`,
entry point :mod:`.main`) and the offline path over bags (:mod:`.offline`).

Importing this package imports no rclpy; only :mod:`.node` does.
"""
