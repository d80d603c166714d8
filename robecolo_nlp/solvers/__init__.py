"""Solver settings files and the drivers that run them (CasADi, NLopt, the NumPy MMA, Pyomo)."""
