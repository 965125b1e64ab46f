"""Open finite-element reference models of the robot (scikit-fem): beam/frame and 3D solid."""
