"""Trainer data side: generation, trajectory synthesis, attribute mining, splits, storage."""
