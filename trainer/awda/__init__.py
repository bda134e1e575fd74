"""AWDA trainer: data generation, training, export and evaluation for one-shot visual imitation."""

__version__ = "0.1.0"
