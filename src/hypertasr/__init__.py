"""HyperTASR reproduction on ManiSkill3."""
