"""Learning and optimisation algorithms: CE-OPO, Q-learning, the CMA-ES trial loop."""
