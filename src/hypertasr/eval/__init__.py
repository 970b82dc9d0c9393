"""Closed-loop keypose evaluation: environment and policy interfaces, the executor, the oracle."""
