"""Test helpers shared by the test packages (importable as ``helpers``: pytest puts test/ on
sys.path).  :mod:`.ros` needs rclpy; the others do not."""
