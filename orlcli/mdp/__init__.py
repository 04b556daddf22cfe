"""Finite MDPs as arrays: the model record, exact solvers and reward shaping."""
