"""DOC swarm message layer: topic/QoS registry, codecs to standard messages, scenario loading."""
