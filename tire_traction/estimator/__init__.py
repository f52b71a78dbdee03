"""The estimator: a ROS-free core (:mod:`.core`), the wiring of one run shared by the node and
the offline path (:mod:`.session`), the rclpy node around them (:mod:`.node`, entry point and
command line :mod:`.main`) and the offline path over bags (:mod:`.offline`).

Importing this package imports no rclpy; only :mod:`.node` does (and :func:`.main.run`, when
it runs).
"""
