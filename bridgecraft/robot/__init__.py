"""The construction layer: a simulated Kinova Jaco arm builds a blueprint under physics."""
