"""Independent checks of a design: the NumPy Monte Carlo checker and the OpenTURNS bridge."""
