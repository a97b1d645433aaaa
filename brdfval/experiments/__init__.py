"""Experiments: the paper's metrics and its cross-validation comparison of sampling methods."""
