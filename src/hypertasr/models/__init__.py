"""Model library: policies, HyperTASR, variants."""
