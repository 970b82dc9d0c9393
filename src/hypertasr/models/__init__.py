"""Model library: the two policy paradigms, HyperTASR, and the variant registry.

Entry points: ``variants.get_variant(name)`` and ``builder.build_policy(spec, cfg, backbone)``
(sizes: ``hypertasr.config.ModelConfig``).  Import the submodules: this package file stays
empty so that reading the registry (``models.variants``) does not build every model class.
"""
