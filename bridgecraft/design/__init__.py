"""Designers that produce blueprints without learning."""

from bridgecraft.design.oracle import DesignError, design, min_blocks

__all__ = ["DesignError", "design", "min_blocks"]
