"""Policies: the torch MLP (with or without biases) and linear policies."""
