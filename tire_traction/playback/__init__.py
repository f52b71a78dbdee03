"""The bag player node: publishes a recorded run's raw messages with their timing."""
