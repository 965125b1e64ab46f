"""gmsh geometry and meshes of the robot, with a cache keyed by design and mesh parameters."""
