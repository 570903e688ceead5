"""Console entry points: ``pegg-train``, ``pegg-eval`` (Hydra apps) and ``pegg-synth``."""
