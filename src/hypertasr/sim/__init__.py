"""Simulation: the ManiSkill task suite, solvers, rendering."""
