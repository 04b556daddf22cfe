"""Environments: RiverSwim, CartPole batch evaluation (and their Gymnasium registrations)."""
