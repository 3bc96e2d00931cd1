"""DOC swarm bringup and tooling (the doc-swarm CLI, monitor, scoring)."""
