"""Learning: Q-table, agents, episodes, training loop, exact optimum. Uses the simulator only through its environment interface."""
