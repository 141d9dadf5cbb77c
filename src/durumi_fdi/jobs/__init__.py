"""Thin jobs: read a stage's inputs, call the pure function, write one MCAP atomically."""
