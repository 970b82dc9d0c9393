"""Frozen encoders: MiniLM language features (tau), the progress VAE (psi), the 2D backbone, and the
store that saves and loads them (``store``).  Their pretraining lives in ``hypertasr.train.encoders``."""
