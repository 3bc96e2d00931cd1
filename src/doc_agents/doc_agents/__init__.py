"""DOC swarm agents: dynamics, gossip KDE, potential-field control, baselines, nodes."""
