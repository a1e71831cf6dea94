"""Capture: marker detection, camera geometry and pose tracking from the videos alone."""
