"""The models of the robot: kinematics, camera, footprint, in-plane and vertical stiffness, moduli laws, material sections, laminates and joint springs."""
