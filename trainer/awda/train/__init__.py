"""Training: samples, augmentation, ADM, the loop, DDP and offline validation."""
