"""DOC swarm macroscopic planner core, planner and monitor nodes, and the doc-swarm launcher."""
