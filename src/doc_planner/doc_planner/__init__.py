"""DOC swarm macroscopic planner core and the planner node."""
