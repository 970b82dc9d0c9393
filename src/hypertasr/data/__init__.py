"""Data: demos, keyframes, keypose samples."""
