"""Benchmark families: each folder holds one family's tasks, scenes, experts and settings."""
