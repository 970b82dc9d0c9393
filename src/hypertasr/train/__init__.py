"""Training: the one generic loop (``loop``), its checkpoints and dvclive curves, optimisers, and
the frozen encoders' pretraining (``encoders``)."""
